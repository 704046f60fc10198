"""The built-in plugins: NCS as in the paper (section 2-6) and T-NCS (section 8),
one ordinary plugin class per stage.

They are discovered, checked and instantiated exactly like third-party
plugins (:mod:`ncs_des.plugins.registry`); a scenario's ``[learner.plugins]``
picks among them by name, and the stage table
(:data:`ncs_des.plugins.stages.STAGES`) names the default of each stage.

==============================  ==============  =======================================
plugin                          stage           module
==============================  ==============  =======================================
``mlp``                         representation  :mod:`.mlp`
``rbf``                         representation  :mod:`.rbf`
``extra_node``                  match           :mod:`.matching`
``any_positive``                match           :mod:`.matching`
``random_matching``             cover           :mod:`.covering`
``centred_random``              cover           :mod:`.covering`
``roulette``                    select_action   :mod:`.selection`
``roulette_controls``           select_action   :mod:`.controls` (continuous-valued actions)
``zcs_bucket_brigade``          reinforce       :mod:`.zcs`
``tncs_semi_markov``            reinforce       :mod:`.tncs`
``tncs_traces``                 reinforce       :mod:`.traces` (eligibility traces)
``zcs_rbf_gradient``            reinforce       :mod:`.gradient` (gradient-descent RBF rules)
``tncs_rbf_gradient``           reinforce       :mod:`.gradient`
``tncs``                        continuation    :mod:`.tncs`
``zcs_ga``                      discover        :mod:`.ga`
``tncs_trial_end_ga``           discover        :mod:`.tncs`
``fitness_roulette``            select_parents  :mod:`.selection`
``self_adaptive``               mutate          :mod:`.mutation`
``none``                        constructivism  :mod:`.constructivism`
``self_adaptive_constructivism`` constructivism :mod:`.constructivism`
``inverse_fitness_roulette``    delete          :mod:`.selection`
``xcs_prediction_array``        select_action   :mod:`.xcs` (accuracy-based NCS)
``xcs_reinforcement``           reinforce       :mod:`.xcs`
``xcs_ga``                      discover        :mod:`.xcs`
``xcs_deletion``                delete          :mod:`.xcs`
``tensorboard``                 (observer)      :mod:`.tensorboard` (the ``track`` extra)
==============================  ==============  =======================================
"""

from ...oldpaths import renamed
from .constructivism import NoConstructivism, SelfAdaptiveConstructivism
from .controls import RouletteControls
from .covering import CentredRandomCover, RandomMatchingCover
from .ga import ZCSGeneticAlgorithm
from .gradient import TNCSRBFGradient, ZCSRBFGradient
from .matching import AnyPositiveMatch, ExtraNodeMatch
from .mlp import MLP
from .mutation import SelfAdaptiveMutation
from .rbf import RBF
from .selection import FitnessRouletteParents, InverseFitnessRouletteDeletion, RouletteActionSelection
from .tensorboard import TensorBoardObserver
from .tncs import TNCSContinuation, TNCSSemiMarkov, TNCSTrialEndGA
from .traces import TNCSTraces
from .xcs import XCSDeletion, XCSGeneticAlgorithm, XCSPredictionArray, XCSReinforcement
from .zcs import ZCSBucketBrigade

BUILTINS = (
    MLP,
    RBF,
    ExtraNodeMatch,
    AnyPositiveMatch,
    RandomMatchingCover,
    CentredRandomCover,
    RouletteActionSelection,
    RouletteControls,
    ZCSBucketBrigade,
    TNCSSemiMarkov,
    TNCSTraces,
    ZCSRBFGradient,
    TNCSRBFGradient,
    TNCSContinuation,
    ZCSGeneticAlgorithm,
    TNCSTrialEndGA,
    FitnessRouletteParents,
    SelfAdaptiveMutation,
    NoConstructivism,
    SelfAdaptiveConstructivism,
    InverseFitnessRouletteDeletion,
    XCSPredictionArray,
    XCSReinforcement,
    XCSGeneticAlgorithm,
    XCSDeletion,
    TensorBoardObserver,
)

#: the classes' old names, still answered with a DeprecationWarning
__getattr__ = renamed(__name__, {
    "ZCSReinforcement": "ZCSBucketBrigade",
    "SemiMarkovReinforcement": "TNCSSemiMarkov",
    "TrialEndGA": "TNCSTrialEndGA",
    "TraceReinforcement": "TNCSTraces",
    "ZCSGradientReinforcement": "ZCSRBFGradient",
    "SemiMarkovGradientReinforcement": "TNCSRBFGradient",
    "InverseFitnessDeletion": "InverseFitnessRouletteDeletion",
    "PredictionArraySelection": "XCSPredictionArray",
})
