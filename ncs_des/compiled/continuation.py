"""T-NCS's continuation at a sensor sample (paper section 8.1), given what
the running action set's members advocate now: drop the action, or keep it
with the set that still advocates the best-supported action, taxing the
members that left.  :func:`ncs_des.plugins.builtin.tncs.continue_or_drop`'s
arithmetic, draw for draw."""

from __future__ import annotations

import numpy as np

from .bucket import tax
from .forward import gather, rbf
from .jit import kernel
from .matching import any_positive, first_highest
from .roulette import wheel

#: what :func:`decide` answers: drop the action, set as it was; drop it, [A] now the members that left; go on
DROP, DROP_TO_LEFT, CONTINUE = 0, 1, 2
#: the RBF genome layout, by position in the ``net`` array of :func:`rbf_sample`: the first column of
#: ``centres``, ``spreads`` and ``w_out``, ``hidden_max``, inputs, outputs, bias (1 or 0)
CENTRES, SPREADS, W_OUT, H, N_IN, N_OUT, BIAS = range(7)


@kernel
def decide(f, A, acts, n_actions, tau, s):
    """``(answer, action, set)`` for action set ``A`` (rows) whose members now
    advocate ``acts`` (-1: no match), fitness ``f`` (taxed in place at rate
    ``tau``), drawing from stream ``s``: :data:`DROP` (nobody still matches,
    or a member drawn by roulette on fitness no longer does: then
    :data:`DROP_TO_LEFT`, ``set`` the members that left), or :data:`CONTINUE`
    with the action of the highest summed fitness among those still matching
    and ``set`` its advocates (the others taxed)."""
    still = acts >= 0
    n_still = 0
    for v in still:
        n_still += v
    if n_still == 0:
        return DROP, -1, A
    if n_still < len(A):
        weights = np.empty(len(A))
        for i in range(len(A)):
            weights[i] = f[A[i]]
        if not still[wheel(weights, 1, s)[0]]:
            return DROP_TO_LEFT, -1, A[~still]
        tax(f, A[~still], tau)
        A, acts = A[still], acts[still]
    sums = np.zeros(n_actions)  # np.bincount with weights: in the members' order
    for i in range(len(A)):
        sums[acts[i]] += f[A[i]]
    best = first_highest(sums)[0]  # np.argmax
    same = acts == best
    if not same.all():
        tax(f, A[~same], tau)
        A = A[same]
    return CONTINUE, best, A


@kernel
def rbf_sample(genome, hidden, f, A, x, net, n_actions, threshold, tau, s):
    """:func:`decide` at input ``x`` (``(1, n_in)``), with what ``A``'s members
    advocate worked out here, as the built-in stages do it: their RBF pass
    (:func:`~.forward.rbf`) from their genomes, then ``any_positive`` matching
    of the first ``n_actions`` outputs at ``threshold``."""
    k, n_hidden, n_in, n_out = len(A), net[H], net[N_IN], net[N_OUT]
    centres = gather(genome, A, net[CENTRES], n_hidden * n_in).reshape((k, n_hidden, n_in))
    spreads = gather(genome, A, net[SPREADS], n_hidden)
    w_out = gather(genome, A, net[W_OUT], n_out * (n_hidden + 1)).reshape((k, n_out, n_hidden + 1))
    out = rbf(centres, spreads, w_out, hidden[A], x, net[BIAS] == 1)
    acts = any_positive(np.ascontiguousarray(out.transpose((2, 0, 1))), n_actions, threshold)[0]
    return decide(f, A, acts, n_actions, tau, s)
