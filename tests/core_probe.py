"""The core's components of one law, on their own: its task (``_core.Task``) and J# (``_core.Inverse``).

What a solver built on the law runs (``backend.core_config`` gives the solver these objects), with
the names of the quantities the tests compare: f and J, ⊖, ⊕, E = ∂e/∂θ, ∂J/∂θ_i and Δθ = J#·t.
"""

from __future__ import annotations

from clik_pin import backend


class CoreProbe:
    """The bound task and inverse of ``law``, on its task's model."""

    def __init__(self, law):
        self.model = backend.core_model(law.task.model)
        self.task = backend.core_task(law.task)
        self.inverse = backend.core_law_inverse(law.inverse)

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
