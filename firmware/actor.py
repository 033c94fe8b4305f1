"""The actor (policy learner) of one template (Sec. III-C, eqs. 10-11): the ASE of
Barto, Sutton and Anderson (1983) over the ARM decoder's active set.

    y(t)         = f( sum_i w_i(t) U_i(t) + noise(t) ),  f = sign     (10)
    w_i(t+1)     = w_i(t) + alpha_a r_hat(t) e_hat_i(t)                (11)
    e_hat_i(t+1) = delta e_hat_i(t) + (1 - delta) y(t) U_i(t)

f maps negative values to -1, positive ones to +1 and 0 to 0 (Sec. III-C); noise(t)
is Gaussian with standard deviation ``sigma`` from a seeded generator. A new neuron
has w = 0, so without noise y would be 0, the trace would stay 0 and nothing would be
learned (docs/firmware.md, learning pitfall 4): with exploration off the template still adds a
tiny tie-breaking noise. The trace is credited the step after the action (pitfall 1):
``learn`` uses e_hat(t), which holds y(t-1) U(t-1), before ``update_trace`` adds
y(t) U(t).

Beyond the paper, a weight is held within +-``limit`` (0: no limit, eq. 11 as
written). Eq. (11) has no decay: in the million-step soak one weight, whose action
was already saturated, grew linearly to 4,458 (docs/soak.md); the default limit of
1,000 is reached by no other weight there (docs/firmware.md, "Actor weight limit").
"""

import numpy as np

__all__ = ["Actor", "sign"]


def sign(x):
    """f of eq. (10): -1, 0 or +1."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


class Actor:
    """Weights w and eligibility e_hat of one template.

    Parameters
    ----------
    neurons : int
    rate : float
        alpha_a of eq. (11).
    delta : float
        Decay of the eligibility trace.
    limit : float
        Every weight stays within [-limit, limit] after eq. (11); 0: no limit.
    """

    def __init__(self, neurons, rate, delta, limit=0.0):
        self.w = np.zeros(neurons)
        self.trace = np.zeros(neurons)
        self.rate = float(rate)
        self.delta = float(delta)
        self.limit = float(limit)

    def activation(self, active):
        """sum_i w_i U_i, the argument of f in eq. (10) without the noise."""
        w = self.w
        return float(sum(w[j] for j in active))

    def act(self, active, noise):
        """Eq. (10): ``y = sign(sum w U + noise)``."""
        return sign(self.activation(active) + noise)

    def learn(self, r_hat):
        """Eq. (11): every weight along its eligibility."""
        if r_hat:
            self.w += (self.rate * r_hat) * self.trace
            if self.limit:
                np.clip(self.w, -self.limit, self.limit, out=self.w)

    def update_trace(self, active, y):
        """The eligibility update of eq. (11) with the action just taken."""
        self.trace *= self.delta
        if active and y:
            self.trace[list(active)] += (1.0 - self.delta) * y

    def clear_trace(self):
        self.trace[:] = 0.0

    def reset_neuron(self, j):
        self.w[j] = 0.0
        self.trace[j] = 0.0
