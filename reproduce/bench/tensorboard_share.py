"""The tensorboard observer's own time per trial, against a run's time per trial (Woods1).

Runs ``scenarios/woods1.toml`` for TRIALS trials (one replicate) with the observer, timing every call of its
``ncs_trial_end`` inside the run (a wrapper around the method), and prints the observer's microseconds a trial,
the run's, and the share; measured inside one run, so that the machine's other load scales both alike.
With ``--bench``: the ``ncs-des bench`` scenario instead (P = 1000, no exploit trials, no history written:
shorter trials, so a larger share), timed as bench times it.
"""

import argparse
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def main(trials: int, every: int, bench: bool = False) -> None:
    from ncs_des.config.loading import load
    from ncs_des.plugins.builtin import tensorboard
    from ncs_des.runs.bench import time_run, woods1
    from ncs_des.runs.runner import run_scenario

    spent = [0.0, 0]
    plain = tensorboard.TensorBoardObserver.ncs_trial_end

    def timed(self, learner, record):
        t0 = time.perf_counter()
        plain(self, learner, record)
        spent[0] += time.perf_counter() - t0
        spent[1] += 1

    timed.__dict__.update(plain.__dict__)  # the @hookimpl marker
    timed.__qualname__ = plain.__qualname__  # a method of the class, for pluggy's inspection
    tensorboard.TensorBoardObserver.ncs_trial_end = timed
    if bench:
        import tensorboardX.proto.event_pb2  # noqa: F401  # as bench's check imports them: before the timing
        import tensorboardX.record_writer  # noqa: F401

        with tempfile.TemporaryDirectory() as tmp:
            sets = ['record.observers=["tensorboard"]', f"params.tensorboard.every={every}",
                    f"params.tensorboard.dir={tmp}"]
            _, whole, _, _ = time_run(woods1(trials, 1000, 1, sets))
        print(f"# .venv/bin/python reproduce/bench/tensorboard_share.py {trials} {every} --bench")
        print(f"observer: {spent[0] * 1e6 / trials:.1f} us a trial ({spent[1]} calls, {spent[0]:.3f} s); "
              f"run: {whole * 1e6 / trials:.1f} us a trial ({whole:.3f} s); share {spent[0] / whole:.2%}")
        return
    with tempfile.TemporaryDirectory() as tmp:
        loaded = load(REPO / "scenarios" / "woods1.toml",
                      [f"run.trials={trials}", "run.exploit_trials=300", "run.runs=1",
                       'record.observers=["tensorboard"]', f"params.tensorboard.every={every}"])
        t0 = time.perf_counter()
        run_scenario(loaded, Path(tmp) / "o.h5")
        whole = time.perf_counter() - t0
    print(f"# .venv/bin/python reproduce/bench/tensorboard_share.py {trials} {every}")
    print(f"observer: {spent[0] * 1e6 / trials:.1f} us a trial ({spent[1]} calls, {spent[0]:.3f} s); "
          f"run: {whole * 1e6 / trials:.1f} us a trial ({whole:.3f} s); share {spent[0] / whole:.2%}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trials", type=int, nargs="?", default=3000, help="trials of the run (default 3000)")
    parser.add_argument("every", type=int, nargs="?", default=1, help="params.tensorboard.every (default 1)")
    parser.add_argument("--bench", action="store_true", help="the ncs-des bench scenario, timed as bench times it")
    args = parser.parse_args()
    main(args.trials, args.every, args.bench)
