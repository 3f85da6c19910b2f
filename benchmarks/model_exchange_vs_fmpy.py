"""Model Exchange: fmu-env (through the fmu_sac package) against FMPy's CVode on the test FMUs of
trainer/fmu-env/tests/c, at the same tolerances.

    python3 benchmarks/model_exchange_vs_fmpy.py [--rtol 1e-6] [--repeats 3]
    python3 benchmarks/model_exchange_vs_fmpy.py --build-only target/me-fmus   # the FMUs only

FMPy's `simulate_fmu(..., fmi_type='ModelExchange', solver='CVode')` integrates with BDF at
relative tolerance rtol and absolute tolerance rtol * nominal; ours runs with `[solver] rtol = atol
= rtol` (nominals are 1 in these models), zero inputs, one RL step per FMPy output interval. For
each FMU and method: the largest difference of any output at the step times (FMPy's value after
an event where it records one at that time), the state and time events each side saw with the
largest difference of their times, and the run's speed in RL steps per second (loading and the
first reset included on both sides), the best of `--repeats` runs.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
import zipfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
C_DIR = os.path.join(HERE, "..", "trainer", "fmu-env", "tests", "c")
MODELS = ["bouncing_ball", "time_events", "robertson", "oscillator"]
METHODS = ["bdf", "esdirk34", "dopri5", "dop853"]


def build_fmu(model, folder, defines=()):
    """folder/<model>.fmu: tests/c/<model>.c compiled with cc, zipped with tests/c/<model>.xml."""
    library = os.path.join(folder, model + ".so")
    flags = ["-D" + d for d in defines]
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", *flags, "-o", library, os.path.join(C_DIR, model + ".c"), "-lm"], check=True)
    path = os.path.join(folder, model + ".fmu")
    with zipfile.ZipFile(path, "w") as archive:
        archive.write(os.path.join(C_DIR, model + ".xml"), "modelDescription.xml")
        archive.write(library, "binaries/linux64/%s.so" % model)
    return path


def ours(path, method, rtol, folder):
    """Runs our env with zero inputs over the default experiment: (times, outputs, events, seconds)."""
    import fmu_sac

    binding = os.path.join(folder, "solver-%s.toml" % method)
    with open(binding, "w") as f:
        f.write('[solver]\nmethod = "%s"\nrtol = %r\natol = %r\n' % (method, rtol, rtol))
    started = time.perf_counter()
    env = fmu_sac.FmuEnv(path, binding=binding)
    names = env.spec_dict["observation_names"]
    observation, _ = env.reset(seed=0)
    zero = np.zeros(len(env.spec_dict["action_names"]))
    rows, events, seen = [observation.astype(np.float64)], [], 0
    h = env.spec_dict["step_size"]
    while True:
        observation, _, terminated, truncated, _ = env.step(zero)
        rows.append(observation.astype(np.float64))
        stats = env.solver_stats()
        count = stats["state_events"] + stats["time_events"] + stats["step_events"]
        if count > seen:
            events.append(stats["last_event_time"])
            seen = count
        if terminated or truncated:
            break
    seconds = time.perf_counter() - started
    times = np.arange(len(rows)) * h
    env.close()
    return times, names, np.array(rows), events, seconds


def fmpy_run(path, names, rtol, step, stop):
    """FMPy's CVode run: (times, outputs at the step times, event times, seconds)."""
    from fmpy import simulate_fmu

    started = time.perf_counter()
    result = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                          output_interval=step, stop_time=stop, output=names, record_events=True)
    seconds = time.perf_counter() - started
    t = result["time"]
    duplicated = np.nonzero(np.diff(t) == 0)[0]
    event_times = sorted(set(float(t[i]) for i in duplicated))
    # one row per step time: the last one FMPy recorded there (after an event)
    grid = np.round(t / step).astype(np.int64)
    on_grid = np.nonzero(np.isclose(t, grid * step, rtol=0, atol=1e-9))[0]
    last = on_grid[np.append(grid[on_grid][1:] != grid[on_grid][:-1], True)]
    values = np.stack([result[n][last] for n in names], axis=1)
    return t[last], values, event_times, seconds


def compare(model, method, rtol, repeats, folder):
    """One table row for `model` under `method`."""
    path = build_fmu(model, folder)
    best_ours = best_fmpy = float("inf")
    for _ in range(repeats):
        times, names, values, events, seconds = ours(path, method, rtol, folder)
        best_ours = min(best_ours, seconds)
        step = times[1] - times[0]
        t_fmpy, v_fmpy, events_fmpy, seconds_fmpy = fmpy_run(path, names, rtol, step, times[-1])
        best_fmpy = min(best_fmpy, seconds_fmpy)
    n = min(len(values), len(v_fmpy))
    error = float(np.max(np.abs(values[:n] - v_fmpy[:n])))
    scale = float(np.max(np.abs(v_fmpy[:n])))
    paired = [min(abs(a - b) for b in events_fmpy) for a in events] if events_fmpy else []
    return {
        "model": model,
        "method": method,
        "steps": len(values) - 1,
        "max_error": error,
        "scale": scale,
        "events_ours": len(events),
        "events_fmpy": len(events_fmpy),
        "event_time_error": max(paired) if paired else 0.0,
        "steps_per_s_ours": (len(values) - 1) / best_ours,
        "steps_per_s_fmpy": (len(values) - 1) / best_fmpy,
        "event_times_ours": events,
        "event_times_fmpy": events_fmpy,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--build-only", metavar="FOLDER", help="only write the test FMUs into FOLDER")
    args = parser.parse_args()
    if args.build_only:
        os.makedirs(args.build_only, exist_ok=True)
        for model in MODELS:
            print(build_fmu(model, args.build_only))
        return
    print("| FMU | ours: method | RL steps | max output difference (max output) | events ours / FMPy | worst event-time difference | RL steps/s ours | FMPy (CVode) | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for model in MODELS:
            for method in args.methods.split(","):
                try:
                    row = compare(model, method, args.rtol, args.repeats, folder)
                except Exception as error:  # a method that cannot integrate the model says why
                    print("| %s | %s | failed: %s |||||||" % (model, method, str(error).splitlines()[0][:120]))
                    continue
                print("| %(model)s | %(method)s | %(steps)d | %(max_error).2e (%(scale).3g) | %(events_ours)d / %(events_fmpy)d | %(event_time_error).1e s | %(steps_per_s_ours).0f | %(steps_per_s_fmpy).0f |" % row
                      + " %.1fx |" % (row["steps_per_s_ours"] / row["steps_per_s_fmpy"]))
                sys.stdout.flush()


if __name__ == "__main__":
    main()
