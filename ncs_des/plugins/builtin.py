"""The built-in plugins: NCS as in the paper, one ordinary plugin per stage.

These are registered exactly like third-party plugins; a scenario's
``[learner.plugins]`` picks among them by name.
"""

from .constructivism import NoConstructivism, SelfAdaptiveConstructivism
from .covering import CentredRandomCover, RandomMatchingCover
from .ga import ZCSGeneticAlgorithm
from .matching import AnyPositiveMatch, ExtraNodeMatch
from .mlp import MLP
from .mutation import SelfAdaptiveMutation
from .rbf import RBF
from .selection import FitnessRouletteParents, InverseFitnessDeletion, RouletteActionSelection
from .tncs import SemiMarkovReinforcement, TNCSContinuation, TrialEndGA
from .zcs import ZCSReinforcement

PLUGINS = [
    MLP(),
    RBF(),
    ExtraNodeMatch(),
    AnyPositiveMatch(),
    RandomMatchingCover(),
    CentredRandomCover(),
    RouletteActionSelection(),
    ZCSReinforcement(),
    ZCSGeneticAlgorithm(),
    FitnessRouletteParents(),
    SelfAdaptiveMutation(),
    NoConstructivism(),
    SelfAdaptiveConstructivism(),
    InverseFitnessDeletion(),
    TNCSContinuation(),
    SemiMarkovReinforcement(),
    TrialEndGA(),
]

#: The paper's NCS (section 2): the default choice for each stage.
DEFAULTS = {
    "representation": "mlp",
    "match": "extra_node",
    "cover": "random_matching",
    "select_action": "roulette",
    "continuation": "tncs",
    "reinforce": "zcs_bucket_brigade",
    "discover": "zcs_ga",
    "select_parents": "fitness_roulette",
    "mutate": "self_adaptive",
    "constructivism": "none",
    "delete": "inverse_fitness_roulette",
}
