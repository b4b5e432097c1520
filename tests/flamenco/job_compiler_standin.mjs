// A small stand-in for the job-compiler API Flamenco Manager gives a job type's
// script (its `author` and `path` modules, `print`, and the job passed to
// compileJob), enough to compile a job here and look at its tasks. Written from
// Flamenco's documentation of job types and commands (flamenco.blender.org,
// "Job Types" and "List of Commands"): author.Task(name, type) makes a task,
// author.Command(type, parameters) a command; task.addCommand, task.addDependency
// and job.addTask put them together.

import { readFileSync } from "node:fs";
import { posix } from "node:path";
import vm from "node:vm";

function task(name, type) {
    if (!String(name).trim() || !String(type).trim()) {
        throw new Error("author.Task(name, type): name and type are required");
    }
    return {
        name,
        type,
        commands: [],
        dependencies: [],
        addCommand(command) { this.commands.push(command); },
        addDependency(other) { this.dependencies.push(other); },
    };
}

// What the script hands over is copied out as data, as the Manager copies it into Go
// values (and so compares equal to this realm's arrays and objects).
const data = (value) => JSON.parse(JSON.stringify(value));

const author = {
    Task: task,
    Command: (type, parameters, totalStepCount = 0) => (
        { type, parameters: data(parameters), totalStepCount }
    ),
};

// Flamenco's path module works on forward-slash paths on every platform.
const path = {
    join: posix.join,
    dirname: posix.dirname,
    basename: posix.basename,
    stem: (p) => posix.basename(p, posix.extname(p)),
};

/** Load a job type script; -> { JOB_TYPE, compile(settings) -> tasks }. */
export function loadJobType(file) {
    const context = vm.createContext({ author, path, print: () => {} });
    vm.runInContext(readFileSync(file, "utf8"), context, { filename: file });
    const JOB_TYPE = data(vm.runInContext("JOB_TYPE", context));
    const compileJob = vm.runInContext("compileJob", context);
    return {
        JOB_TYPE,
        compile(settings) {
            const job = { name: "test job", settings: { ...settings }, tasks: [] };
            job.addTask = (t) => job.tasks.push(t);
            compileJob(job);
            return job.tasks;
        },
    };
}
