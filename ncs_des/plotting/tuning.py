"""A tuning study's figures: its optimisation history and its parameters' importances (``ncs-des plot DIR``).

Both are Optuna's own matplotlib visualisations; the importances are
PED-ANOVA's (:class:`optuna.importance.PedAnovaImportanceEvaluator`), which
needs no scikit-learn, over the complete trials.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any


def plot_tune(study: Any, out_dir: Path, stem: str) -> list[Path]:
    """Write ``STEM-optimisation-history.png`` and (with two or more complete
    trials and a searched key) ``STEM-importances.png`` into ``out_dir``; their paths."""
    import matplotlib  # lazy: a figure is drawn only when asked for

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after the backend is chosen
    import optuna  # lazy: an optional dependency, the `tune` extra
    from optuna.visualization import matplotlib as vis  # lazy: as above

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []

    def save(ax: Any, name: str) -> None:
        figure = ax.get_figure(root=True)
        figure.set_size_inches(10, 5)  # room for dotted keys as labels
        figure.tight_layout()
        path = out_dir / f"{stem}-{name}.png"
        figure.savefig(path, dpi=120)
        plt.close(figure)
        written.append(path)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        save(vis.plot_optimization_history(study), "optimisation-history")
        complete = [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]
        if len(complete) >= 2 and study.best_trial.params:
            save(vis.plot_param_importances(study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()),
                 "importances")
    return written
