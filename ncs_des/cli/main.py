"""The ``ncs-des`` command line.

``ncs-des run SCENARIO.toml -o OUT.h5 [--set KEY=VALUE ...] [--runs N] [--jobs J] [--force | --resume]``
``ncs-des plot FILE.h5 [-o DIR] [--lineage [--run R] [--top N]]``, ``ncs-des plot STUDY_DIR --by KEY``
``ncs-des summary FILE.h5 | DIR [--csv]``
``ncs-des compare A.h5 | DIR B.h5 | DIR [...] [--metric M ...] [--csv]``
``ncs-des cells FILE.h5 [--run N] [--snapshot K] [--csv]``
``ncs-des rules FILE.h5 [--run N] [--snapshot K] [--top N] [--csv]``
``ncs-des trials FILE.h5 [--run N] [--slow F] [--csv]``
``ncs-des export FILE.h5 [--run N] [--snapshot K] -o RULES.h5 [--force]``
``ncs-des sweep STUDY.toml -o DIR [--jobs J] [--dask [ADDRESS]]``
``ncs-des tune STUDY.toml -o DIR [--trials N] [--jobs J] [--dask [ADDRESS]]``
``ncs-des validate SCENARIO.toml [--set ...]``
``ncs-des plugins``
``ncs-des bench [--trials N] [--population P] [--seed S] [--repeat R] [--arena SCENARIO] [--set KEY=VALUE ...]``
``ncs-des robot serve SCENARIO.toml [--address tcp://HOST:PORT] [--speed F] [--latency MS] [--jitter MS] [--drop P]
[--disconnect-after S] [--seed N] [--set ...]``
``ncs-des --version``

Errors the user can fix print one line (``ncs-des: error: ...``) and exit 2,
without a traceback.  Any other exception (a bug, a plugin's, memory running
out) prints one line too, says where a run's partial history is, and exits 1;
``--debug`` or ``NCS_DES_DEBUG=1`` shows its traceback instead.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from pathlib import Path

from ..errors import LinkLost, NcsError, one_line
from ..version import __version__

EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a tool killed by the signal reports it


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (``ncs-des: error: ...``, status 2), not a usage block."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"ncs-des: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ncs-des", description="Neural learning classifier systems on a discrete-event kernel.")
    p.add_argument("--version", action="version", version=f"ncs-des {__version__}")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", help="on an unexpected error, show its traceback (also: NCS_DES_DEBUG=1)"
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name: str, **kw) -> argparse.ArgumentParser:
        return sub.add_parser(name, parents=[common], **kw)  # type: ignore[list-item]  # (any parser can be a parent)

    def scenario_args(sp):
        sp.add_argument("scenario", help="scenario TOML file")
        sp.add_argument(
            "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
            help="override a scenario key by dotted path, e.g. --set run.trials=3000 (repeatable)",
        )

    r = command("run", help="run a scenario and write its HDF5 history")
    scenario_args(r)
    r.add_argument("-o", "--output", help="history file (default: <scenario name>.h5 in the current folder)")
    r.add_argument("--force", action="store_true", help="replace an existing output file (and discard a partial one)")
    r.add_argument("--resume", action="store_true", help="continue the partial history a stopped or killed run left")
    r.add_argument("--runs", type=int, help="replicates (overrides run.runs)")
    r.add_argument("--jobs", type=int, default=1, help="replicates run in parallel processes (default 1)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")

    sw = command("sweep", help="run a study: settings over a grid, replicates of each point, resumable")
    sw.add_argument("study", help="study TOML file (a base scenario, [set], [grid], replicates)")
    sw.add_argument("-o", "--output", required=True, help="folder for the points' histories, index.csv and study.json")
    sw.add_argument("--jobs", type=int, default=1,
                    help="replicates run in parallel processes, or Dask workers (default 1)")
    sw.add_argument(
        "--dask", nargs="?", const="", metavar="ADDRESS",
        help="run the replicates on Dask: a LocalCluster of --jobs workers, or the scheduler at "
             "ADDRESS (tcp://HOST:PORT)",
    )  # fmt: skip
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")

    tu = command("tune", help="search a scenario's settings with Optuna (TPE, median pruner), each trial a "
                 "history; resumable")
    tu.add_argument("study", help="tuning study TOML file (a base scenario, [set], [search], [objective], replicates)")
    tu.add_argument("-o", "--output", required=True, help="folder for the trials' histories, the Optuna database, "
                    "index.csv and study.json")
    tu.add_argument("--trials", type=int, help="finished trials the study should have (default: the file's trials); "
                    "a larger number continues it")
    tu.add_argument("--jobs", type=int, default=1, help="trials run at once, in processes or Dask workers (default 1)")
    tu.add_argument("--dask", nargs="?", const="", metavar="ADDRESS",
                    help="run the trials on Dask: a LocalCluster of --jobs workers, or the scheduler at ADDRESS")
    tu.add_argument("--no-progress", action="store_true", help="no progress bar")

    v = command("validate", help="check a scenario without running it")
    scenario_args(v)

    pl = command("plot", help="draw a history's figures as PNG (several: also compared on one axes)")
    pl.add_argument("history", nargs="+",
                    help="history files (several: their curves compared), or a study folder with --by")
    pl.add_argument("-o", "--output-dir", help="folder for the PNGs (default: next to the first history)")
    pl.add_argument("--labels", help="comma-separated curve labels for the comparison (default: file names)")
    pl.add_argument("--trials", type=int, help="comparison x range: the first N trials")
    pl.add_argument(
        "--trajectory", type=int, metavar="TRIAL", help="robot arena: also draw this logged trial's path (see --run)"
    )
    pl.add_argument("--run", type=int, default=0, help="run index for --trajectory and --lineage (default 0)")
    pl.add_argument(
        "--lineage", action="store_true",
        help="also a Muller plot of the run's hidden-node classes and the ancestry tree of its fittest final rules",
    )  # fmt: skip
    pl.add_argument("--top", type=int, default=10, metavar="N",
                    help="--lineage: trace the N fittest final rules (default 10)")
    pl.add_argument("--by", metavar="KEY", help="a study folder: overlay the points' curves, one line per value of KEY")

    s = command("summary", help="print a history's summary, or a study folder's table (one row per point)")
    s.add_argument("history", help="a history file, or a folder ncs-des sweep or tune wrote")
    s.add_argument("--csv", action="store_true",
                   help="as CSV: a history's headline numbers (one row), a study folder's table, or a tuning "
                        "study's trials (one row each)")

    c = command("compare", help="compare histories or study points run by run: medians with bootstrap 95%% "
                "intervals, Mann-Whitney U p-values and Vargha-Delaney A against the first")
    c.add_argument("inputs", nargs="+", metavar="HISTORY",
                   help="history files (each one group: its runs), or study folders (each point one group)")
    c.add_argument("--metric", action="append", metavar="M",
                   help="a per-run figure (repeatable; default: the headline one, exploit_steps in a maze, "
                        "time_last in the arena)")  # fmt: skip
    c.add_argument("--csv", action="store_true", help="as CSV: one row per metric and group")

    t = command("trials",
                help="one run's slow trials, and where their time went (bumps, time-outs, drops, circling, revisits)")
    t.add_argument("history", help="history file (OUT.h5, or the OUT.h5.partial folder of a stopped run)")
    t.add_argument("--run", type=int, default=0, help="run index (default 0)")
    t.add_argument("--slow", type=float, default=1.5, metavar="F",
                   help="list the trials that took more than F times the optimum "
                        "(default 1.5; 0: every trial)")  # fmt: skip
    t.add_argument("--optimum", type=float, help="the optimum to compare with (default: the run's recorded one)")
    t.add_argument("--radius", type=float, default=0.1, help="revisits: metres from an earlier place (default 0.1)")
    t.add_argument("--lag", type=float, default=5.0, help="revisits: seconds since that place at least (default 5)")
    t.add_argument("--csv", action="store_true", help="the table as CSV")

    c = command("cells", help="per maze cell: the final rule-base's action and its rules' hidden nodes")
    c.add_argument("history", help="history file (OUT.h5, or the OUT.h5.partial folder of a stopped run)")
    c.add_argument("--run", type=int, default=0, help="run index (default 0)")
    c.add_argument("--snapshot", type=int, default=-1, metavar="K",
                   help="snapshot index from 0, or negative from the end (default -1: the last)")  # fmt: skip
    c.add_argument("--csv", action="store_true", help="one row per blank cell as CSV")

    ru = command("rules",
                 help="a snapshot's rule-base as a table, fittest first: rates, hidden nodes, age, generation, founder")
    ru.add_argument("history", help="history file (OUT.h5, or the OUT.h5.partial folder of a stopped run)")
    ru.add_argument("--run", type=int, default=0, help="run index (default 0)")
    ru.add_argument("--snapshot", type=int, default=-1, metavar="K",
                    help="snapshot index from 0, or negative from the end (default -1: the last)")  # fmt: skip
    ru.add_argument("--top", type=int, metavar="N", help="only the N fittest (default: 20, or all with --csv)")
    ru.add_argument("--csv", action="store_true",
                    help="every column as CSV (in a maze: the action advocated in each cell)")

    ex = command("export", help="write one snapshot's rule-base of a history as a rule-base file "
                                "(for [learner] init_from)")
    ex.add_argument("history", help="history file (OUT.h5, or the OUT.h5.partial folder of a stopped run)")
    ex.add_argument("--run", type=int, default=0, help="run index (default 0)")
    ex.add_argument("--snapshot", type=int, default=-1, metavar="K",
                    help="snapshot index from 0, or negative from the end (default -1: the last)")  # fmt: skip
    ex.add_argument("-o", "--output", required=True, help="rule-base file to write (HDF5)")
    ex.add_argument("--force", action="store_true", help="replace an existing output file")

    command("plugins",
            help="list the plugins of each stage, the observers, their parameters, the world kinds, and problems")

    b = command("bench", help="measure environment steps per second (Woods1, GA on)")
    b.add_argument("--trials", type=int, default=4000, help="trials to time (default 4000)")
    b.add_argument("--population", type=int, default=1000, help="rule-base size (default 1000)")
    b.add_argument("--seed", type=int, default=1, help="the benchmark scenario's run.seed (default 1)")
    b.add_argument("--repeat", type=int, default=3, help="timed repetitions; the best is reported")
    b.add_argument("--arena", metavar="SCENARIO", help="time this robot-arena scenario instead (simulated s per s)")
    b.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the timed scenario by dotted path, after the options above, e.g. "
                        "--set 'record.observers=[\"tensorboard\"]' (repeatable; an observer's files go where "
                        "a run without -o puts them, e.g. ncs-des.tb/ here)")  # fmt: skip

    rb = command("robot", help="the robot link: serve a simulated LinuxBot (docs/robot.md)")
    rsub = rb.add_subparsers(dest="robot_command", metavar="serve", required=True, parser_class=_Parser)
    rs = rsub.add_parser("serve", parents=[common],  # type: ignore[list-item]  # (any parser can be a parent)
                         help="serve the scenario's arena over the link as a simulated LinuxBot, until SIGINT/SIGTERM")
    scenario_args(rs)
    rs.add_argument("--address", metavar="tcp://HOST:PORT",
                    help="where to listen (port 0: a free one, printed); default: the scenario's world.address")
    rs.add_argument("--speed", type=float, default=1.0, metavar="F",
                    help="the robot's clock runs F times wall time (default 1)")
    rs.add_argument("--latency", type=float, default=0.0, metavar="MS",
                    help="delay every message the robot sends by MS wall milliseconds (default 0)")
    rs.add_argument("--jitter", type=float, default=0.0, metavar="MS",
                    help="and by a further uniform 0..MS wall milliseconds, kept in order (default 0)")
    rs.add_argument("--drop", type=float, default=0.0, metavar="P",
                    help="drop each sensors or heartbeat message with probability P, never an event (default 0)")
    rs.add_argument("--disconnect-after", type=float, metavar="S",
                    help="close each connection S wall seconds after its hello (default: never)")
    rs.add_argument("--seed", type=int, default=0, help="seed of the drops and the jitter (default 0)")
    return p


def _load(args):
    from ..config.loading import load

    overrides = list(args.overrides)
    if getattr(args, "runs", None) is not None:
        overrides.append(f"run.runs={args.runs}")
    return load(args.scenario, overrides)


def _resume_command(args, out: Path, resume: bool = True) -> str:
    """The command that continues this run (``resume``), or that starts it again."""
    words = ["ncs-des", "run", args.scenario, "-o", str(out)]
    for item in args.overrides:
        words += ["--set", item]
    if args.runs is not None:
        words += ["--runs", str(args.runs)]
    if args.jobs > 1:
        words += ["--jobs", str(args.jobs)]
    if not resume:
        return shlex.join(words + ["--force"] * args.force + ["--resume"] * args.resume)
    return shlex.join(words + ["--resume"])


def cmd_run(args) -> int:
    from ..analysis import format_summary, summary
    from ..analysis.summary import plural
    from ..history.schema import partial_path
    from ..runs.runner import get_ready, run_scenario
    from ..runs.validation import check

    if args.output is not None and not args.output.strip():
        raise NcsError("-o: expected a history file name, got an empty one")
    args.jobs = _jobs(args)
    out = Path(args.output) if args.output else Path.cwd() / (Path(args.scenario).stem + ".h5")
    args.stopped = f": before the run started; nothing was written; run again with: {_resume_command(args, out, False)}"
    loaded = _load(args)
    checked = check(loaded, parallel=min(args.jobs, loaded.config.run.runs), folder=out.parent, root=not args.resume)
    for note in loaded.notes:
        _note(note)
    # refuse before the progress bar starts; run_scenario checks no more
    ready = get_ready(checked, out, args.force, args.resume)
    args.partial = partial_path(out)  # named if the run fails
    _one_blas_thread(args.jobs)
    cfg = loaded.config
    total = cfg.run.runs * cfg.run.trials
    complete: list[str] = []
    try:
        path, status = _stoppable(
            args, total, f"{Path(args.scenario).stem} ({plural(cfg.run.runs, 'run')})", lambda progress: run_scenario(
                loaded, out, force=args.force, jobs=args.jobs, progress=progress, resume=args.resume, say=_note,
                complete=complete.append, ready=ready),
            lambda: _resume_command(args, out), lambda: _resume_command(args, out, False),
        )  # fmt: skip
    except LinkLost as exc:  # a robot lost: the run is checkpointed at its last trial boundary
        kept = f"; kept in {args.partial}" if args.partial.exists() else ""
        raise LinkLost(f"{exc}{kept}; resume with: {_resume_command(args, out)}") from None
    if status is not None:
        return status
    args.stopped = f" after {path} was complete"
    if complete:  # --resume found it finished: one line
        print(complete[0])
        return 0
    print(f"wrote {path}")
    print(format_summary(summary(path)))
    return 0


def _note(text: str) -> None:
    print(f"ncs-des: note: {text}", file=sys.stderr)


def _jobs(args) -> int:
    """``--jobs``, refused below 1 and capped at the CPUs this process may use (with a note)."""
    if args.jobs < 1:
        raise NcsError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if args.jobs > cpus:
        _note(f"--jobs {args.jobs} is more than the {cpus} CPUs this process may use; running {cpus} at once")
        return cpus
    return args.jobs


def _one_blas_thread(jobs: int) -> None:
    """With parallel replicate processes, one BLAS thread each: no oversubscription."""
    if jobs > 1:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        os.environ.setdefault("OMP_NUM_THREADS", "1")


def _progress_bar(args, total: int, desc: str):
    if args.no_progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="trial", desc=desc, file=sys.stderr)


def _stoppable(args, total: int, desc: str, work, resume_with, again_with=None):
    """``(work(progress), None)`` under a progress bar, or ``(None, status)``
    when a signal stopped it: one line saying what was kept and the command
    that continues (``resume_with()``; ``again_with()`` when nothing was kept)."""
    from ..runs.signals import Interrupted, name

    bar = _progress_bar(args, total, desc)
    try:
        return work(bar.update if bar is not None else None), None
    except Interrupted as exc:
        if bar is not None:
            bar.close()
            bar = None
        then = {"resume": f"; resume with: {resume_with()}", "nothing": "",
                "again": f"; run again with: {(again_with or resume_with)()}"}[exc.then]  # fmt: skip
        print(f"ncs-des: stopped by {name(exc.signum)}: {exc}{then}", file=sys.stderr)
        return None, exc.status
    finally:
        if bar is not None:
            bar.close()


def cmd_sweep(args) -> int:
    from ..runs.validation import check
    from ..studies import load_study, sweep

    if args.dask:
        from ..studies.dask_address import check_address

        check_address(args.dask)
    if args.dask:  # a scheduler's own workers run the replicates, not this machine's CPUs
        if args.jobs != 1:
            _note(f"--jobs {args.jobs} is not used with --dask {args.dask}: the scheduler's workers run the replicates")
        args.jobs = 1
    else:
        args.jobs = _jobs(args)
    rerun = ["ncs-des", "sweep", args.study, "-o", args.output] + (["--jobs", str(args.jobs)] if args.jobs > 1 else [])
    rerun += ["--dask", args.dask] if args.dask else ["--dask"] if args.dask == "" else []
    args.stopped = f": before the sweep started; nothing was written; run again with: {shlex.join(rerun)}"
    # each point validated as if --jobs of its replicates ran at once here (a conservative memory check);
    # its fresh world's attributes are kept for its history's root, so the sweep builds no world for them
    study = load_study(args.study, lambda loaded: check(loaded, parallel=args.jobs, root=True))
    args.partial, args.continue_with = Path(args.output), "the same command continues it"  # named if the sweep fails
    _one_blas_thread(args.jobs)
    total = sum(p.loaded.config.run.trials for p in study.points) * study.config.replicates
    out, status = _stoppable(
        args, total, f"{Path(args.study).stem} ({len(study.points)} points x {study.config.replicates})",
        lambda progress: sweep(study, Path(args.output), jobs=args.jobs, progress=progress, dask=args.dask),
        lambda: shlex.join(rerun),
    )
    if status is not None:
        return status
    args.stopped = f" after {out} was complete"
    print(f"wrote {out}: {len(study.points)} points x {study.config.replicates} replicates (index.csv)")
    return 0


def cmd_tune(args) -> int:
    from ..plugins.pruning import require_optuna
    from ..runs.validation import check
    from ..studies.tune import check_folder, load_tune, tune

    require_optuna("ncs-des tune")
    if args.trials is not None and args.trials < 1:
        raise NcsError(f"--trials: expected a whole number >= 1, got {args.trials}")
    if args.dask:
        from ..studies.dask_address import check_address

        check_address(args.dask)
    args.jobs = _jobs(args) if args.dask is None else max(1, args.jobs)
    rerun = ["ncs-des", "tune", args.study, "-o", args.output]
    rerun += ["--trials", str(args.trials)] if args.trials else []
    rerun += ["--jobs", str(args.jobs)] if args.jobs > 1 else []
    rerun += ["--dask", args.dask] if args.dask else ["--dask"] if args.dask == "" else []
    args.stopped = f": before the study started; nothing was written; run again with: {shlex.join(rerun)}"
    study = load_tune(args.study, lambda loaded: check(loaded, parallel=args.jobs))
    check_folder(Path(args.output), study)  # before the progress bar
    args.partial, args.continue_with = Path(args.output), "the same command continues it"
    _one_blas_thread(args.jobs)
    trials = args.trials or study.config.trials
    total = trials * study.config.replicates * (study.base.config.run.trials if study.base is not None else 0)
    out, status = _stoppable(
        args, total, f"{Path(args.study).stem} ({trials} trials x {study.config.replicates})",
        lambda progress: tune(study, Path(args.output), trials=trials, jobs=args.jobs, progress=progress,
                              dask=args.dask),
        lambda: shlex.join(rerun),
    )
    if status is not None:
        return status
    from ..studies.tune_table import format_tune

    args.stopped = f" after {out} was complete"
    print(f"wrote {out} (index.csv, study.json, {study.config.storage} database)")
    print(format_tune(out))
    return 0


def cmd_validate(args) -> int:
    from ..analysis.summary import plural
    from ..runs.runner import validate

    loaded = _load(args)
    disk = validate(loaded, folder=Path.cwd())  # where `run` writes without -o
    for note in loaded.notes:
        _note(note)
    cfg = loaded.config
    print(f"{args.scenario}: ok ({plural(cfg.run.runs, 'run')} x {plural(cfg.run.trials, 'trial')}, "
          f"{plural(len(cfg.changes), 'change')}); {disk}")
    return 0


def _plot_study(args) -> list:
    """``plot DIR --by KEY``: per setting of the other grid keys, one PNG per compared dataset."""
    from ..plotting.figures import compared, plot_compare
    from ..studies.table import groups_by

    folder = Path(args.history[0])
    out = Path(args.output_dir) if args.output_dir else folder
    fixed = _fixed_settings(folder)
    written = []
    for number, (others, curves) in enumerate(groups_by(folder, args.by)):
        labels, paths = zip(*curves, strict=True)
        subtitle = "; ".join(filter(None, [others, fixed]))
        for name in compared(paths):
            target = out / f"by-{args.by}-{number}-{name}.png"
            written.append(plot_compare(paths, labels, target, name, trials=args.trials, title=folder.name,
                                        subtitle=subtitle))  # fmt: skip
        if others:
            print(f"{out / f'by-{args.by}-{number}-*.png'}: {others}")
    return written


def _fixed_settings(folder) -> str:
    """The settings every point of a study shares beyond its grid (its ``[set]``), as ``key = value, ...``
    (``run.runs``, the replicates, left out)."""
    from ..studies.table import study_points

    points, keys = study_points(folder)
    shared = None
    for point in points:
        pairs = [tuple(o.split("=", 1)) for o in point.get("overrides", []) if "=" in o]
        mine = [(k, v) for k, v in pairs if k not in keys and k != "run.runs"]
        shared = mine if shared is None else [p for p in shared if p in mine]
    return ", ".join(f"{k} = {v}" for k, v in shared or [])


def cmd_plot(args) -> int:
    from ..plotting.figures import compared, history_stem, plot_compare, plot_history
    from ..studies.table import is_study_folder
    from ..studies.tune import is_tune_folder

    if len(args.history) == 1 and is_tune_folder(args.history[0]) and args.by is None:
        from ..plotting.tuning import plot_tune
        from ..plugins.pruning import require_optuna
        from ..studies.tune import optuna_study

        require_optuna("plotting a tuning study")
        folder = Path(args.history[0])
        for path in plot_tune(optuna_study(folder), Path(args.output_dir) if args.output_dir else folder,
                              folder.name or "tune"):
            print(f"wrote {path}")
        return 0
    if args.by is not None:
        if len(args.history) != 1 or not is_study_folder(args.history[0]):
            raise NcsError("--by: name one study folder (one that ncs-des sweep wrote)")
        for path in _plot_study(args):
            print(f"wrote {path}")
        return 0
    for history in args.history:
        _refuse_folder(history)
    if args.lineage:
        _check_top(args.top)
    written = []
    for history in args.history:
        written += plot_history(history, args.output_dir)
        if args.trajectory is not None:
            from ..plotting.arena import plot_trajectory

            out = Path(args.output_dir) if args.output_dir else Path(history).parent
            name = f"{history_stem(history)}-arena-run{args.run}-trial{args.trajectory}.png"
            written.append(plot_trajectory(history, out / name, args.run, args.trajectory))
        if args.lineage:
            from ..plotting.lineage import plot_lineage

            written += plot_lineage(history, args.output_dir, args.run, args.top)
    if len(args.history) > 1:
        labels = args.labels.split(",") if args.labels else [history_stem(h) for h in args.history]
        if len(labels) != len(args.history):
            raise NcsError(f"--labels: {len(labels)} labels for {len(args.history)} histories")
        out = Path(args.output_dir) if args.output_dir else Path(args.history[0]).parent
        stem = "-vs-".join(history_stem(h) for h in args.history)
        for name in compared(args.history):
            written.append(plot_compare(args.history, labels, out / f"{stem}-{name}.png", name, trials=args.trials))
    for path in written:
        print(f"wrote {path}")
    return 0


def _refuse_folder(history) -> None:
    """``plot DIR`` of a study folder or of another folder: say what to do (a partial history is a folder too)."""
    from ..history.schema import PARTIAL_SUFFIX
    from ..studies.table import is_study_folder, study_points

    path = Path(history)
    if not path.is_dir() or path.name.endswith(PARTIAL_SUFFIX):
        return
    if is_study_folder(path):
        _, keys = study_points(path)
        raise NcsError(f"{history}: a study folder: plot its points with --by KEY (grid keys: "
                       f"{', '.join(keys) or 'none'}), "
                       f"or name one of its histories (see {path / 'index.csv'})")  # fmt: skip
    raise NcsError(f"{history}: a folder, not a history: name an OUT.h5 (or the OUT.h5.partial of a stopped run), "
                   "or a study folder with --by KEY")  # fmt: skip


def cmd_summary(args) -> int:
    from ..analysis import format_summary, metadata, summary
    from ..analysis.tables import format_csv
    from ..history.metadata import one_line
    from ..studies.table import format_table, is_study_folder, study_table
    from ..studies.tune import is_tune_folder

    if is_tune_folder(args.history):
        from ..studies.tune_table import format_tune, trial_table

        print(format_csv(*trial_table(args.history)) if args.csv else format_tune(args.history),
              end="" if args.csv else "\n")
        return 0
    if is_study_folder(args.history):
        table = study_table(args.history)
        print(format_csv(*table) if args.csv else format_table(*table), end="\n" if not args.csv else "")
        return 0
    s = summary(args.history)
    if args.csv:
        row = {k: v for k, v in s.items() if k not in ("arena", "changes")}
        row.update({f"arena_{k}": v for k, v in s.get("arena", {}).items()})
        print(format_csv(list(row), [[_rounded(v, None) for v in row.values()]]), end="")
        return 0
    print(format_summary(s))
    print(one_line(metadata(args.history)))
    return 0


def _compare_groups(inputs) -> list[tuple[str, list[dict]]]:
    """``(name, per-run figures)`` per group: a history is one (named by its path), a study folder one per point."""
    from ..analysis.summary import per_run
    from ..studies.table import is_study_folder, point_runs

    groups = []
    for item in inputs:
        path = Path(item)
        if is_study_folder(path):
            groups += [(f"{item}: {name}", runs) for name, runs in point_runs(path)]
        elif path.is_dir() and not path.name.endswith(".partial"):
            raise NcsError(f"{item}: a folder without study.json: name a history (OUT.h5) or a folder ncs-des sweep "
                           "wrote")  # fmt: skip
        else:
            groups.append((item, per_run(path)))
    return groups


def cmd_compare(args) -> int:
    from ..analysis.compare import LEVEL, RESAMPLES, compare
    from ..analysis.tables import aligned, format_csv

    groups = _compare_groups(args.inputs)
    known = sorted({k for _, runs in groups for r in runs for k in r})
    if not known:
        raise NcsError(f"{args.inputs[0]}: no runs to compare (no finished or partial run in any input)")
    metrics = args.metric or ["time_last" if "time_last" in known else "exploit_steps"]
    for m in metrics:
        if m not in known:
            raise NcsError(f"--metric {m}: not a per-run figure of these histories (known: {', '.join(known)})")
    columns = ["metric", "group", "runs", "median", "ci_low", "ci_high", "U", "p", "A", "values"]
    results = [(m, compare([(name, [r.get(m, math.nan) for r in runs]) for name, runs in groups])) for m in metrics]
    if args.csv:
        table = [[m, r.group, len(r.values), *(_rounded(x, None) for x in (r.median, r.low, r.high, r.u, r.p, r.a)),
                  " ".join(str(_rounded(v, None)) for v in r.values)] for m, rows in results for r in rows]
        print(format_csv(columns, table), end="")
        return 0
    print(f"median [{LEVEL:.0%} bootstrap interval, {RESAMPLES} resamples]; against {groups[0][0]}: two-sided "
          "Mann-Whitney U, its p, and Vargha-Delaney A = P(run > run of the first) + P(tie)/2")
    for m, rows in results:
        body = [[r.group, str(len(r.values)), _cell(r.median),
                 "-" if math.isnan(r.low) else f"[{_cell(r.low)}, {_cell(r.high)}]",
                 _cell(r.u), "-" if math.isnan(r.p) else f"{r.p:.3g}", _cell(r.a),
                 " ".join(_cell(v) for v in r.values)] for r in rows]
        print(f"\n{m}")
        print(aligned(["group", "runs", "median", "95% interval", "U", "p", "A", "values"], body))
    return 0


def cmd_trials(args) -> int:
    from ..analysis.slow import slow_trials
    from ..analysis.tables import aligned, format_csv

    found = slow_trials(args.history, args.run, args.slow, args.optimum, args.radius, args.lag)
    columns, rows = found["columns"], found["rows"]
    if args.csv:
        from ..history.reader import tick_seconds

        decimals = _decimals(tick_seconds(args.history))
        places = [decimals if c == "time_s" or c.endswith("_s") else None for c in columns]
        print(format_csv(columns, [[_rounded(v, d) for v, d in zip(row, places, strict=False)] for row in rows]),
              end="")
        return 0
    unit = found["unit"]
    print(f"{args.history}: run {args.run}: {len(rows)} of {found['trials']} trials took more than {args.slow:g} x "
          f"the optimum ({found['optimum']:.3g} {unit})")  # fmt: skip
    if rows:
        print(aligned(columns, [[_cell(v) for v in row] for row in rows]))
    if unit == "s":
        slow = [row[0] for row in rows]
        if any(t not in found["logged"] for t in slow):
            print("'-': not logged; record.actions_every = 1 logs every trial's actions and path")
        drawn = [t for t in slow if t in found["paths"]]
        if drawn:
            print(f"the path of a trial: ncs-des plot {shlex.quote(args.history)} --run "
                  f"{args.run} --trajectory {drawn[0]}")
    return 0


def _decimals(tick: float) -> int:
    """Decimal places that hold a multiple of ``tick`` seconds exactly (0.001 s: 3)."""
    return max(0, -math.floor(math.log10(tick) + 1e-9)) if tick > 0 else 6


def _rounded(value, decimals):
    """A CSV value without float noise: seconds to the tick's ``decimals``, other floats to
    9 significant digits (17.199999999999996 -> 17.2); whole numbers and NaN as they are."""
    if not isinstance(value, float) or not math.isfinite(value):
        return value
    return round(value, decimals) if decimals is not None else float(f"{value:.9g}")


def _cell(value) -> str:
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def cmd_cells(args) -> int:
    from ..analysis.cells import cell_report, format_grid, maze_at
    from ..analysis.tables import format_csv

    world, learner, trial = maze_at(args.history, args.run, args.snapshot)
    report = cell_report(world, learner)
    if args.csv:
        columns = ["row", "col", "action", "action_name", "match_size", "action_set_size", "mean_hidden",
                   "fittest_hidden", "distance", "optimal"]  # fmt: skip
        rows = [[*c["cell"], *(c[k] for k in columns[2:])] for c in report]
        print(format_csv(columns, [[_value(v, None) for v in row] for row in rows]), end="")
        return 0
    k = _snapshot_position(args.history, args.run, args.snapshot)
    print(f"{args.history}: run {args.run}, snapshot {k} (after trial {trial})")
    print(format_grid(world, report))
    return 0


def _snapshot_position(history, run: int, snapshot: int) -> int:
    """Snapshot ``snapshot`` (negative: from the end) as its index from 0, as ``rules`` names it."""
    from ..history.reader import opened, run_group

    with opened(history) as f:
        return int(snapshot) % len(run_group(f, run)["snapshots"]["trial"])


def cmd_rules(args) -> int:
    import numpy as np
    import pandas as pd

    from ..analysis.frames import rules
    from ..analysis.tables import aligned, format_csv

    _check_top(args.top)
    table = rules(args.history, args.run, args.snapshot)
    table = table.iloc[np.lexsort((table.index.to_numpy(), -table["fitness"].to_numpy()))]  # fittest first, ties by id
    top = args.top if args.top is not None else None if args.csv else 20
    shown = table.head(top) if top else table
    cells = [c for c in table.columns if c.startswith("act_")]
    if args.csv:
        frame = shown.reset_index()
        print(format_csv(list(frame.columns),
                         [[_value(v, pd.NA) for v in row] for row in frame.itertuples(index=False)]), end="")
        return 0
    columns = ["fitness", "mu", "psi", "omega", "hidden", "age", "generation", "founder", "operator"]
    head = ["id", *columns] + (["matched", "advocates"] if cells else [])
    body = []
    for rule, row in shown.iterrows():  # at most --top rows
        line = [str(rule)] + [_cell(_value(row[c], pd.NA)) for c in columns]
        if cells:
            line += [str(row["matched"]), "".join("." if row[c] < 0 else str(int(row[c])) for c in cells)]
        body.append(line)
    a = table.attrs
    print(f"{args.history}: run {args.run}, snapshot {a['snapshot']} (after trial {a['trial']}): "
          f"{len(shown)} of {len(table)} rules, fittest first")  # fmt: skip
    print(aligned(head, body))
    if cells:
        print("advocates: the action each rule advocates in each blank cell ('.': it does not match), cells "
              + " ".join(c[4:] for c in cells))  # fmt: skip
    return 0


def _check_top(top) -> None:
    """``--top``: None (the default) or a whole number of rules, 1 or more."""
    if top is not None and top < 1:
        raise NcsError(f"--top {top}: expected a whole number of rules, 1 or more")


def _value(value, missing):
    """A pandas cell as a plain Python value: numpy scalars unwrapped, ``missing`` (pandas' NA) as NaN."""
    if value is missing:
        return math.nan
    return value.item() if hasattr(value, "item") else value


def cmd_export(args) -> int:
    from ..analysis.export import export_rules

    if not args.output.strip():
        raise NcsError("-o: expected a rule-base file name, got an empty one")
    facts = export_rules(args.history, args.run, args.snapshot, Path(args.output), args.force)
    print(f"wrote {facts['path']}: {facts['rules']} rules of run {facts['source_run']}, snapshot "
          f"{facts['source_snapshot']} (after trial {facts['source_trial']}) of {args.history}")
    return 0


def cmd_plugins(args) -> int:
    from ..plugins.registry import find_plugins
    from ..worlds.registry import world_kinds
    from .listing import format_plugins

    print(format_plugins(find_plugins(), world_kinds()))
    return 0


def cmd_bench(args) -> int:
    from ..runs.bench import bench

    if args.arena:
        from ..runs.bench import bench_arena

        bench_arena(args.arena, args.trials, args.repeat, args.overrides)
        return 0
    bench(trials=args.trials, population=args.population, seed=args.seed, repeat=args.repeat,
          overrides=args.overrides)
    return 0


def cmd_robot(args) -> int:
    """``robot serve``: the simulated LinuxBot, until SIGINT or SIGTERM (then one line, status 0)."""
    import signal

    from pydantic import ValidationError

    from ..config.loading import read_data
    from ..config.messages import format_validation
    from ..errors import ScenarioError
    from ..link.transport import listen
    from ..runs.signals import name
    from ..worlds.arena.config import ArenaConfig
    from ..worlds.robot.linuxbot import Faults, Server, arena_table, table_address

    if not (math.isfinite(args.speed) and 0 < args.speed <= 1e6):
        raise NcsError(f"--speed {args.speed:g}: expected a rate above 0 and at most 1000000 (times wall time)")
    faults = Faults(args.latency, args.jitter, args.drop, args.disconnect_after, args.seed)
    problem = faults.problem()
    if problem is not None:
        raise NcsError(problem)
    _, data, source = read_data(args.scenario, args.overrides)
    world = data.get("world")
    table = arena_table(world, source)
    try:
        cfg = ArenaConfig.model_validate(table)
    except ValidationError as exc:
        raise ScenarioError(format_validation(exc, f"{source}: world")) from None
    address = args.address if args.address is not None else table_address(world)
    if address is None:
        raise NcsError(f"--address: expected tcp://HOST:PORT ({source} has no world.address)")
    listener = listen(address)
    server = Server(listener, cfg, args.speed, faults, say=lambda line: print(line, flush=True))
    stopped_by: list[int] = []

    def stop(signum, frame):
        stopped_by.append(signum)
        server.stop()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        print(f"listening on {listener.address}", flush=True)
        server.serve()
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    how = f"stopped by {name(stopped_by[0])}" if stopped_by else "stopped"
    print(f"ncs-des robot serve: {how} after {server.connections} connections", flush=True)
    return 0


COMMANDS = {
    "run": cmd_run,
    "sweep": cmd_sweep,
    "tune": cmd_tune,
    "validate": cmd_validate,
    "plot": cmd_plot,
    "summary": cmd_summary,
    "compare": cmd_compare,
    "cells": cmd_cells,
    "rules": cmd_rules,
    "export": cmd_export,
    "trials": cmd_trials,
    "plugins": cmd_plugins,
    "bench": cmd_bench,
    "robot": cmd_robot,
}


def _failed(exc: Exception, args) -> int:
    """An unexpected exception as one line: what, where in the code, and where the run's partial history is."""
    partial = getattr(args, "partial", None)
    how = getattr(args, "continue_with", "--resume continues it")
    kept = f"; what the run wrote is in {partial} ({how})" if partial is not None and partial.exists() else ""
    print(f"ncs-des: error: {args.command} failed: {one_line(exc)}{kept}; --debug shows the traceback", file=sys.stderr)
    return EXIT_FAILED


def main(argv=None) -> int:
    from contextlib import nullcontext

    from ..runs.signals import Aborted, at_once, name

    args = _parser().parse_args(argv)
    debug = args.debug or bool(os.environ.get("NCS_DES_DEBUG"))
    if debug:
        os.environ["NCS_DES_DEBUG"] = "1"  # replicate processes inherit it
    try:
        # run and sweep: a signal outside the run's own handling (start-up, the last lines) stops at once, in one line
        with at_once() if args.command in ("run", "sweep", "tune") else nullcontext():
            return COMMANDS[args.command](args)
    except Aborted as exc:
        print(f"ncs-des: stopped by {name(exc.signum)}{getattr(args, 'stopped', '')}", file=sys.stderr)
        return 128 + exc.signum
    except BrokenPipeError:  # `ncs-des plugins | head -3`: the reader has gone; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the flush at exit does not fail again
        return EXIT_BROKEN_PIPE
    except NcsError as exc:  # (several lines: one per problem, e.g. each way a rule-base file misfits)
        for line in str(exc).splitlines() or [""]:
            print(f"ncs-des: error: {line}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # before a run's own handlers were in place, or outside a run
        print("ncs-des: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if debug:
            raise
        return _failed(exc, args)


if __name__ == "__main__":
    sys.exit(main())
