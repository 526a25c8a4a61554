"""The core's components of one law, on their own: its task (``_core.Task``), J# (``_core.Inverse``),
the law itself (``_core.ClikLaw``) and the SNS saturation (``_core.saturate``).

What a solver built on the law runs (``backend.core_config`` gives the solver these objects), with
the names of the quantities the tests compare: f and J, ⊖, ⊕, E = ∂e/∂θ, ∂J/∂θ_i, Δθ = J#·t, the
law's Δθ(θ) and ∂Δθ/∂θ at one sample, and the saturated Δθ in a velocity box.
"""

from __future__ import annotations

import numpy as np

from clik_pin import backend
from clik_pin.inverse import core_law_inverse


class CoreProbe:
    """The bound task, inverse and law of ``law`` (a ``clik_pin.reference.law.ClikLaw``), on its task's model."""

    def __init__(self, law):
        self.model = backend.core_model(law.task.model)
        self.task = backend.core_task(law.task)
        self.inverse = core_law_inverse(law.inverse)
        self.law = backend.core.ClikLaw(self.model, self.task, self.inverse, law.alpha)

    def task_kinematics(self, q):
        """(f(q), J(q))."""
        return self.task.kinematics(self.model, q)

    def task_error(self, x_d, x):
        """x_d ⊖ x (eq. 8)."""
        return self.task.error(x_d, x)

    def task_integrate(self, x, v):
        """x ⊕ v."""
        return self.task.integrate(x, v)

    def task_error_jacobian(self, q, x_d):
        """E = ∂e/∂θ of e(θ) = x_d ⊖ f(θ) at q."""
        return self.task.error_jacobian(self.model, q, x_d)

    def task_jacobian_derivatives(self, q):
        """∂J/∂θ_i for each tangent direction i."""
        return self.task.jacobian_derivatives(self.model, q)

    def inverse_apply(self, jacobian, task_vector, q):
        """Δθ = J#·t at q, with task priority's null-space term (eq. 9)."""
        return self.inverse.apply(self.model, jacobian, task_vector, q)

    def law_velocity(self, q, x_d, dx_d, lower=None, upper=None):
        """Δθ(q) of eq. (9) at one sample x_d, Δx_d; saturated (SNS) into [lower, upper] when given."""
        return self.law.velocity(q, x_d, dx_d, *_box(lower, upper))

    def law_velocity_jacobian(self, q, x_d, dx_d, exact, lower=None, upper=None):
        """∂Δθ/∂θ at one sample: eq. (26) (exact) or −αJ#J; the saturated law's when a box is given."""
        return self.law.velocity_jacobian(q, x_d, dx_d, exact, *_box(lower, upper))

    def saturate(self, jacobian, task_vector, lower, upper):
        """The SNS saturation (Δθ, held, s, critical) of J·Δθ = s·t in [lower, upper] with the law's J#."""
        return backend.core.saturate(jacobian, task_vector, lower, upper, self.inverse)


def _box(lower, upper):
    """A velocity box as the core takes it: both empty for none."""
    if lower is None and upper is None:
        return np.empty(0), np.empty(0)
    return lower, upper
