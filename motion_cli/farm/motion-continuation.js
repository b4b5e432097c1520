// A Flamenco job type: a motion-continuation batch over many takes on a render farm.
//
// Put this file in the `scripts` folder beside `flamenco-manager` (or link it there),
// and submit jobs with `python -m motion_cli.farm.flamenco` (README, "On a farm").
// The job compiles to one task per chunk of inputs, each running the batch for its
// inputs on a worker's Blender (`blender -b --factory-startup -P .../motion_cli/batch.py
// -- ... --only I-J`: each input into its folder under `out`, with its record), and a
// merge task last that builds summary.json, summary.md and report.html from the
// records. Every path must be the same on every worker (shared storage).

const JOB_TYPE = {
    label: "Motion Continuation",
    description: "Continue takes past a cut with a motion model, measure and render each",
    settings: [
        { key: "inputs", type: "string", required: true,
          description: "Takes to continue (.blend, .bvh, H3.6M/CMU .txt), one path per line" },
        { key: "out", type: "string", subtype: "dir_path", required: true,
          description: "Folder for the results: one folder per input, then the summary" },
        { key: "project", type: "string", subtype: "dir_path", required: true,
          description: "The motion-continuation checkout the workers run (its add-on and batch)" },
        { key: "cut", type: "int32",
          description: "Scene frame of the cut (the last observed frame); unset: cut_fraction" },
        { key: "cut_fraction", type: "float", default: 0.6, propargs: { min: 0, max: 1 },
          description: "Where to cut without a cut frame, as a share of each take" },
        { key: "horizon", type: "float", default: 1.0,
          description: "Seconds to predict past the cut" },
        { key: "model", type: "string", default: "dgcn",
          description: "cha, dgcn, zero-velocity, constant-velocity or a weights file" },
        { key: "variations", type: "int32", default: 1,
          description: "How many different continuations the model makes" },
        { key: "engine", type: "string", default: "workbench", choices: ["workbench", "eevee"],
          description: "Render engine of the comparison video" },
        { key: "size", type: "string", default: "960x720",
          description: "Video frame size, WIDTHxHEIGHT" },
        { key: "no_render", type: "bool", default: false,
          description: "Skip the video and the strip (measure only)" },
        { key: "chunk_size", type: "int32", default: 4, propargs: { min: 1 },
          description: "Inputs per task" },
    ],
};

// A setting's value, or its default from JOB_TYPE: a job submitted through the REST
// API carries only the settings its submitter gave.
function setting(settings, key) {
    if (settings[key] !== undefined && settings[key] !== null) return settings[key];
    const declared = JOB_TYPE.settings.find((s) => s.key === key);
    if (declared.required) throw `the "${key}" setting is required: ${declared.description}`;
    return declared.default;
}

function inputList(text) {
    return String(text).split("\n").map((line) => line.trim()).filter((line) => line);
}

// The batch's options common to every task (each gets every input: the inputs'
// folder names depend on the whole list).
function batchArguments(settings, inputs) {
    const args = [...inputs, "--out", setting(settings, "out")];
    const cut = setting(settings, "cut");
    if (cut === undefined) args.push("--cut-fraction", `${setting(settings, "cut_fraction")}`);
    else args.push("--cut", `${cut}`);
    args.push(
        "--horizon", `${setting(settings, "horizon")}`,
        "--model", setting(settings, "model"),
        "--variations", `${setting(settings, "variations")}`,
        "--engine", setting(settings, "engine"),
        "--size", setting(settings, "size"),
    );
    if (setting(settings, "no_render")) args.push("--no-render");
    return args;
}

function blenderCommand(settings, args) {
    const script = path.join(setting(settings, "project"), "motion_cli", "batch.py");
    return author.Command("exec", {
        exe: "{blender}",
        args: ["-b", "--factory-startup", "-P", script, "--", ...args],
    });
}

function compileJob(job) {
    const settings = job.settings;
    const inputs = inputList(setting(settings, "inputs"));
    if (inputs.length === 0) throw "no inputs: give the takes' paths, one per line";
    const chunk = setting(settings, "chunk_size");
    if (!(chunk >= 1)) throw `chunk_size must be 1 or more, not ${chunk}`;
    const common = batchArguments(settings, inputs);

    const merge = author.Task("merge", "blender");
    for (let first = 1; first <= inputs.length; first += chunk) {
        const last = Math.min(first + chunk - 1, inputs.length);
        const task = author.Task(`continue-${first}-${last}`, "blender");
        task.addCommand(blenderCommand(settings, [...common, "--only", `${first}-${last}`]));
        job.addTask(task);
        merge.addDependency(task);
    }
    merge.addCommand(blenderCommand(settings, [...common, "--merge"]));
    job.addTask(merge);
}
