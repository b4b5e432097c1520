// The Flamenco job type compiles a job's settings into the tasks and commands
// expected: one task per chunk of inputs running the batch in Blender, a merge
// task last that waits for them all. Run: node --test tests/flamenco/
import assert from "node:assert/strict";
import { fileURLToPath } from "node:url";
import test from "node:test";

import { loadJobType } from "./job_compiler_standin.mjs";

const SCRIPT = fileURLToPath(
    new URL("../../motion_cli/farm/motion-continuation.js", import.meta.url),
);
const jobType = loadJobType(SCRIPT);
const inputs = Array.from({ length: 10 }, (_, i) => `/farm/takes/take_${i + 1}.bvh`);
const settings = {
    inputs: inputs.join("\n"),
    out: "/farm/results",
    project: "/farm/motion-continuation",
    horizon: 2.0,
    model: "cha",
    variations: 3,
    engine: "eevee",
    size: "640x480",
    chunk_size: 4,
};
const blender = ["-b", "--factory-startup", "-P", "/farm/motion-continuation/motion_cli/batch.py"];
const common = [
    ...inputs, "--out", "/farm/results", "--cut-fraction", "0.6", "--horizon", "2",
    "--model", "cha", "--variations", "3", "--engine", "eevee", "--size", "640x480",
];

test("a 10-input job in chunks of 4 compiles to 3 batch tasks and a merge", () => {
    const tasks = jobType.compile(settings);
    assert.deepEqual(tasks.map((t) => t.name),
        ["continue-1-4", "continue-5-8", "continue-9-10", "merge"]);
    assert.ok(tasks.every((t) => t.type === "blender" && t.commands.length === 1));
    for (const [task, only] of tasks.slice(0, 3).map((t, i) => [t, ["1-4", "5-8", "9-10"][i]])) {
        assert.deepEqual(task.commands[0].type, "exec");
        assert.deepEqual(task.commands[0].parameters,
            { exe: "{blender}", args: [...blender, "--", ...common, "--only", only] });
        assert.deepEqual(task.dependencies, []);
    }
    const merge = tasks.at(-1);
    assert.deepEqual(merge.commands[0].parameters,
        { exe: "{blender}", args: [...blender, "--", ...common, "--merge"] });
    assert.equal(merge.dependencies.length, 3);
    tasks.slice(0, 3).forEach((t, i) => assert.equal(merge.dependencies[i], t));
});

test("every input is in exactly one chunk, whatever the chunk size", () => {
    for (const chunk_size of [1, 3, 10, 25]) {
        const tasks = jobType.compile({ ...settings, chunk_size }).slice(0, -1);
        const covered = tasks.flatMap((t) => {
            const [first, last] = t.commands[0].parameters.args.at(-1).split("-").map(Number);
            return Array.from({ length: last - first + 1 }, (_, i) => first + i);
        });
        assert.deepEqual(covered, inputs.map((_, i) => i + 1));
        assert.equal(tasks.length, Math.ceil(10 / chunk_size));
    }
});

test("a cut frame replaces the fraction; no_render and defaults reach the batch", () => {
    const minimal = { inputs: `  ${inputs[0]}\n\n${inputs[1]}  \n`, out: "/o", project: "/p",
                      cut: 120, no_render: true };
    const [task, merge] = jobType.compile(minimal);
    assert.deepEqual(task.commands[0].parameters.args.slice(5), [
        inputs[0], inputs[1], "--out", "/o", "--cut", "120", "--horizon", "1",
        "--model", "dgcn", "--variations", "1", "--engine", "workbench", "--size", "960x720",
        "--no-render", "--only", "1-2",
    ]);
    assert.equal(merge.name, "merge");
});

test("a job without what it needs is refused, saying what is missing", () => {
    for (const key of ["inputs", "out", "project"]) {
        const given = { ...settings };
        delete given[key];
        assert.throws(() => jobType.compile(given), new RegExp(`"${key}" setting is required`));
    }
    assert.throws(() => jobType.compile({ ...settings, inputs: "\n \n" }), /no inputs/);
    assert.throws(() => jobType.compile({ ...settings, chunk_size: 0 }), /chunk_size/);
});

test("the job type declares the settings the compiler reads", () => {
    const keys = jobType.JOB_TYPE.settings.map((s) => s.key);
    assert.deepEqual(keys, ["inputs", "out", "project", "cut", "cut_fraction", "horizon",
        "model", "variations", "engine", "size", "no_render", "chunk_size"]);
});
