"""The ARM algorithm as the paper writes it (Sec. III-A, steps 1-6, eqs. (1)-(3)), in
floating point: the reference that the fixed-point golden model approximates.

It makes the same resolved choices as the hardware (``docs/arm-decoder.md``): a
neuron is active when d < T; a new neuron is active; with the memory full the
nearest neuron takes S; the pruning candidate is the active neuron with the lowest
Pr, pruned when rnd() > Pr; Pr decays only while several neurons are active; eq. (3)
runs once per decode that updated a neuron. Inputs are real vectors in [0, 1]^n.
"""

import numpy as np

__all__ = ["FloatArmDecoder"]


class FloatArmDecoder:
    """Floating-point ARM decoder.

    Parameters
    ----------
    neurons, dims : int
    t_ini, t_min, pr_min, alpha, gamma, eta : float
        The paper's constants (thresholds in normalised units, n-dimensional L1).
    prune_at : int
        Pruning runs while at least this many neurons are in use.
    rnd : callable
        Returns the next rnd() in (0, 1). The golden model's LFSR can be passed in
        (``lambda: lfsr_state / 2**16``) so that both draw the same numbers.
    """

    def __init__(self, *, neurons, dims, t_ini, t_min, pr_min, alpha, gamma, eta,
                 prune_at=0, rnd):
        self.neurons, self.dims = neurons, dims
        self.t_ini, self.t_min, self.pr_min = t_ini, t_min, pr_min
        self.alpha, self.gamma, self.eta = alpha, gamma, eta
        self.prune_at = prune_at
        self.rnd = rnd
        self.c = np.zeros((neurons, dims))
        self.t = np.zeros(neurons)
        self.pr = np.zeros(neurons)
        self.valid = np.zeros(neurons, dtype=bool)

    def decode(self, s):
        """One step; returns ``(active, created, pruned, full)``."""
        s = np.asarray(s, dtype=float)
        d = np.abs(self.c - s).sum(axis=1)                       # step 2
        act = np.flatnonzero(self.valid & (d < self.t)).tolist()
        used = int(self.valid.sum())
        if not act:
            if used < self.neurons:                               # step 3
                j = int(np.argmin(self.valid))
                self.c[j], self.t[j], self.pr[j], self.valid[j] = s, self.t_ini, 1.0, True
                return (j,), j, None, False
            act = [int(np.argmin(np.where(self.valid, d, np.inf)))]
            full = True
        else:
            full = False
        pruned = None
        if len(act) >= 2 and used >= self.prune_at:               # step 5
            cand = min(act, key=lambda j: (self.pr[j], j))
            if self.rnd() > self.pr[cand]:
                pruned = cand
        for j in act:                                             # step 4
            if j == pruned:
                self.valid[j] = False
                self.c[j], self.t[j], self.pr[j] = 0, 0, 0
                continue
            self.c[j] += self.alpha * self.t[j] * (s - self.c[j])            # (1)
            np.clip(self.c[j], 0.0, 1.0, out=self.c[j])
            self.t[j] -= self.gamma * (self.t[j] - self.t_min)             # (2)
            if len(act) >= 2:
                self.pr[j] -= self.eta * (self.pr[j] - self.pr_min)        # step 5
        self.t_ini -= self.gamma * (self.t_ini - self.t_min)              # (3)
        return tuple(j for j in act if j != pruned), None, pruned, full
