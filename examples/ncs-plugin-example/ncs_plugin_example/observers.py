"""An observer with per-run state: a CSV line per trial."""

from pydantic import BaseModel, ConfigDict, Field

from ncs_des.plugins import Plugin, hookimpl


class TrialLogParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    path: str = Field("trials-{run}.csv", description="CSV file per run; {run} is the run index")


class TrialLog(Plugin):
    """Observer ``trial_log``: writes ``trial,steps,reward`` for every trial of a run."""

    name = "trial_log"
    Params = TrialLogParams

    def __init__(self, params):
        super().__init__(params)
        self.file = None  # per run: each run has its own instance

    @hookimpl
    def ncs_run_start(self, learner, world, run_index):
        self.file = open(self.params.path.format(run=run_index), "w", encoding="utf-8")
        self.file.write("trial,steps,reward\n")

    @hookimpl
    def ncs_trial_end(self, learner, record):
        self.file.write(f"{record['trial']},{record['steps']},{record['reward']}\n")

    @hookimpl
    def ncs_run_end(self, learner, world, run_index):
        self.file.close()
