"""An observer with per-run state: a CSV line per trial, kept across a resumed run."""

from pydantic import BaseModel, ConfigDict, Field

from ncs_des.plugins import Plugin, hookimpl


class TrialLogParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    path: str = Field("{history}.trials-{run}.csv",
                      description="CSV file per run; {run} is the run index, {history} the history's path without "
                                  ".h5 (in a sweep, each point's), {point} the study point's number (0 outside one)")


class TrialLog(Plugin):
    """Observer ``trial_log``: writes ``trial,steps,reward`` for every trial of a run.

    Its state is an open file; a checkpoint saves how much of it belongs to
    the trials run so far, and a resumed run cuts the file back to that and
    appends, so the log is that of one uninterrupted run."""

    name = "trial_log"
    Params = TrialLogParams

    def __init__(self, params):
        super().__init__(params)
        self.path = None
        self.file = None  # per run: each run has its own instance

    @hookimpl
    def ncs_run_start(self, learner, world, run_index, context):
        history = context.beside("") if context.out is not None else "trials"
        point = context.point.number if context.point is not None else 0
        self.path = self.params.path.format(run=run_index, history=history, point=point)

    @hookimpl
    def ncs_trial_end(self, learner, record):
        if self.file is None:  # opened at the first trial: a resumed run reopens it in ncs_restore instead
            self.file = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 - held across hooks, closed at run end
            self.file.write("trial,steps,reward\n")
        self.file.write(f"{record['trial']},{record['steps']},{record['reward']}\n")

    @hookimpl
    def ncs_checkpoint(self, learner):
        if self.file is None:
            return None
        self.file.flush()
        return {"size": self.file.tell()}

    @hookimpl
    def ncs_restore(self, learner, state):
        self.file = open(self.path, "r+", encoding="utf-8")  # noqa: SIM115 - held across hooks, closed at run end
        self.file.truncate(state["size"])
        self.file.seek(state["size"])

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        if self.file is not None:
            self.file.close()
