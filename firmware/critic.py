"""The critic of one template (Sec. III-B, eqs. 5-9): the ACE of Barto, Sutton and
Anderson (1983) over the ARM decoder's active set.

    p(t)         = sum_i v_i(t) U_i(t)                               (7)
    r_hat(t)     = r_t + gamma_d p(t) - p(t-1)                        (5)
    v_i(t+1)     = v_i(t) + beta r_hat(t) u_bar_i(t)                  (8)
    u_bar_i(t+1) = lambda u_bar_i(t) + (1 - lambda) U_i(t)            (9)

U is the set of active neurons the decoder reports (U_i in {0, 1}). Timing (the
reward of an action arrives one step later, docs/firmware.md, learning pitfall 1): at step t the
template first computes p(t) from the new active set, then ``r_hat`` with the reward
of the previous action and the stored p(t-1), updates v through u_bar(t), which still
holds U(t-1), and only then adds U(t) to the trace (eq. 9). The trace decays with
lambda alone, not gamma_d * lambda (pitfall 3).
"""

import numpy as np

__all__ = ["Critic"]


class Critic:
    """Weights v and trace u_bar of one template, one entry per decoder neuron.

    Parameters
    ----------
    neurons : int
        N of the template's decoder.
    beta, lam, discount : float
        beta of eq. (8), lambda of eq. (9), gamma_d of eq. (5).
    """

    def __init__(self, neurons, beta, lam, discount):
        self.v = np.zeros(neurons)
        self.trace = np.zeros(neurons)
        self.beta = float(beta)
        self.lam = float(lam)
        self.discount = float(discount)

    def value(self, active):
        """p(t) of eq. (7) for an active set (a tuple of neuron indices)."""
        v = self.v
        return float(sum(v[j] for j in active))

    def td_error(self, r, p, p_prev):
        """r_hat of eq. (5): ``r + gamma_d p(t) - p(t-1)``."""
        return r + self.discount * p - p_prev

    def learn(self, r_hat):
        """Eq. (8): every weight along its trace."""
        if r_hat:
            self.v += (self.beta * r_hat) * self.trace

    def update_trace(self, active):
        """Eq. (9) with the current active set."""
        self.trace *= self.lam
        if active:
            self.trace[list(active)] += 1.0 - self.lam

    def clear_trace(self):
        self.trace[:] = 0.0

    def reset_neuron(self, j):
        """A created or pruned neuron starts from nothing: v_j = 0 and no trace."""
        self.v[j] = 0.0
        self.trace[j] = 0.0
