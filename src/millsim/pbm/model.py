"""The microscale population balance model: hold-up, feed, discharge and their time integration.

    dw/dt = (A_body + A_bed / W + A_surface - diag(d)) w + f        (millsim.pbm.operators)
    dP/dt = R w                                                      (what has left through the grate)

w: hold-up by component x size x fracture-energy class (kg); W: the sub-DEM part of it; d: discharge
rate of each state (1/s); f: feed (kg/s); P: accumulated product, by (component, size), by
(component, fracture-energy class) and through the pebble ports by (component, size).

The dynamic equations are stiff (fines are stressed many times a second, coarse rocks leave over
minutes): they are integrated by the BDF method of scipy with the analytic Jacobian. Because every
Jacobian has the same zero column sums as the equations, each Newton iterate keeps the total mass
exactly (a linear invariant), so feed = hold-up change + product holds to round-off, whatever the
step size. The steady state (dw/dt = 0) is solved directly: for a given W the equations are linear,
w(W) = -(A(W) - diag(d))^-1 f, and W is the root of sum(w(W)[sub-DEM]) - W (safeguarded Newton). Mass
moves only to finer sizes, so A(W) - diag(d) is block lower triangular and each solve is a forward
substitution over its diagonal (fracture-energy) blocks. A
captured bed has a fixed mass, so the beds break at most a fixed mass per second: a feed beyond it has no
steady state (the mill fills up), and is refused with that message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from millsim._validation import InputError, require_nonnegative
from millsim.pbm.discharge import GrateDischarge
from millsim.pbm.grid import PbmGrid
from millsim.pbm.operators import Operators


class BedsOverloaded(InputError):
    """No steady state: the captured beds cannot break the sub-DEM material fed (its hold-up grows without bound)."""


@dataclass(frozen=True)
class Feed:
    """Fresh feed: total solids rate (kg/s), each component's share, and each component's size distribution.

    ``size_fractions``: (n_components, n_sizes) mass fractions on the grid's classes, each row summing to 1.
    Feed particles are pristine. A zero rate is a batch mill.
    """

    rate_kg_per_s: float
    component_shares: tuple
    size_fractions: np.ndarray

    def __post_init__(self):
        require_nonnegative("feed rate", self.rate_kg_per_s)
        shares = np.asarray(self.component_shares, float)
        if np.any(shares < 0) or abs(shares.sum() - 1.0) > 1e-9:
            raise InputError(f"feed component shares = {shares.tolist()!r} are invalid: they must be >= 0 and sum to 1")
        fr = np.asarray(self.size_fractions, float)
        if fr.ndim != 2 or fr.shape[0] != shares.size:
            raise InputError(f"feed size fractions {fr.shape} must be (components, sizes), one row per component")
        if np.any(fr < 0) or np.any(np.abs(fr.sum(axis=1) - 1.0) > 1e-6):
            raise InputError(f"feed size distribution sums to {fr.sum(axis=1).round(6).tolist()!r}: each component's "
                             "mass fractions must be >= 0 and sum to 1")
        object.__setattr__(self, "component_shares", tuple(float(s) for s in shares / shares.sum()))
        object.__setattr__(self, "size_fractions", fr / fr.sum(axis=1, keepdims=True))

    def state_rates(self, pristine):
        """(C, N, J) feed rate of each state, kg/s."""
        shares = np.asarray(self.component_shares)
        return self.rate_kg_per_s * shares[:, None, None] * self.size_fractions[:, :, None] * pristine


@dataclass
class PbmTrajectory:
    """A solved population balance: hold-up and accumulated product at each output time.

    times_s (T,); holdup_kg (T, C, N, J); product_kg (T, C, N) accumulated through the grate since t = 0;
    product_energy_kg (T, C, J) the same by fracture-energy class; pebble_kg (T, C, N) the pebble-port part;
    fed_kg (T,) accumulated feed.
    """

    grid: PbmGrid
    times_s: np.ndarray
    holdup_kg: np.ndarray
    product_kg: np.ndarray
    product_energy_kg: np.ndarray
    pebble_kg: np.ndarray
    fed_kg: np.ndarray
    steady_state_reached: bool = False

    @property
    def mass_balance_relative_error(self):
        """max over times of |fed - (hold-up change + product)| / (initial hold-up + fed)."""
        total = self.holdup_kg.sum(axis=(1, 2, 3))
        out = self.product_kg.sum(axis=(1, 2))
        scale = total[0] + self.fed_kg
        err = np.abs(self.fed_kg - (total - total[0]) - out) / np.where(scale > 0, scale, 1.0)
        return float(err.max())


class PopulationBalance:
    """The MPBM of one mill: operators (from the spectra), feed and discharge.

    ``discharge``: a :class:`GrateDischarge`, or None for a batch mill.
    """

    def __init__(self, operators: Operators, feed: Feed | None = None, discharge: GrateDischarge | None = None):
        self.operators = operators
        self.grid = operators.grid
        g = self.grid
        C, N, J = g.shape
        if discharge is not None and discharge.grate_aperture_mm >= g.size_edges_mm[0]:
            raise InputError(f"grate_aperture_mm = {discharge.grate_aperture_mm!r} is invalid: it must lie below the "
                             f"top size of the classes ({g.size_edges_mm[0]:g} mm)")
        self.feed = feed
        self.discharge = discharge
        f = np.zeros(g.shape) if feed is None else feed.state_rates(operators.pristine)
        if feed is not None and feed.size_fractions.shape != (C, N):
            raise InputError(f"the feed covers {feed.size_fractions.shape} (components, sizes); the grid has {(C, N)}")
        self.feed_rate = f.ravel()
        sizes = g.representative_size_mm
        d_size = np.zeros(N) if discharge is None else discharge.rates(sizes)
        self.discharge_rate = np.broadcast_to(d_size[None, :, None], g.shape).ravel().copy()
        pebble = np.zeros(N) if discharge is None else discharge.pebble_share(sizes)
        self.bed_mask = np.broadcast_to(~g.dem_size[None, :, None], g.shape).ravel()
        self.has_bed = bool(np.any(operators.bed))
        self.fixed = operators.body + operators.surface - np.diag(self.discharge_rate)
        # rows of R: product by (c, i), by (c, j), pebble ports by (c, i)
        idx = np.arange(g.n_states).reshape(g.shape)
        n = g.n_states
        r_size = np.zeros((C * N, n))
        r_energy = np.zeros((C * J, n))
        r_pebble = np.zeros((C * N, n))
        for c in range(C):
            for i in range(N):
                r_size[c * N + i, idx[c, i]] = d_size[i]
                r_pebble[c * N + i, idx[c, i]] = d_size[i] * pebble[i]
            for j in range(J):
                r_energy[c * J + j, idx[c, :, j]] = d_size
        self.accumulators = np.vstack([r_size, r_energy, r_pebble])
        # mass moves only to finer sizes and never between components: with the states ordered (component,
        # size, energy) every rate matrix is block lower triangular in J x J blocks (checked, not assumed)
        self._block = J if all(_block_lower_triangular(m, J) for m in (self.fixed, operators.bed)) else None

    # ------------------------------------------------------------------ the equations
    def bed_mass(self, w):
        return float(w[self.bed_mask].sum())

    def rate_matrix(self, w_bed_kg):
        """A(W) - diag(d), the right-hand side's matrix at a sub-DEM hold-up W (kg)."""
        if not self.has_bed or w_bed_kg <= 0:
            return self.fixed
        return self.fixed + self.operators.bed / w_bed_kg

    def derivative(self, w):
        out = self.fixed @ w + self.feed_rate
        wb = self.bed_mass(w)
        if self.has_bed and wb > 0:
            out += self.operators.bed @ w / wb
        return out

    def jacobian(self, w):
        wb = self.bed_mass(w)
        jac = self.rate_matrix(wb)
        if self.has_bed and wb > 0:
            jac = jac - np.outer(self.operators.bed @ w / wb**2, self.bed_mask.astype(float))
        return jac

    # ------------------------------------------------------------------ solving
    def initial_state(self, holdup_kg=None, size_fractions=None, mass_kg=None, component_shares=None):
        """A pristine hold-up: ``mass_kg`` spread by size fractions (C, N) and component shares, or given (C, N, J)."""
        g = self.grid
        if holdup_kg is not None:
            w = np.asarray(holdup_kg, float)
            if w.shape != g.shape or np.any(w < 0) or not np.all(np.isfinite(w)):
                raise InputError(f"initial hold-up must be a finite array >= 0 of shape {g.shape}")
            return w.ravel().copy()
        fr = np.asarray(size_fractions, float)
        shares = np.asarray(component_shares if component_shares is not None else [1.0] * g.n_components, float)
        shares = shares / shares.sum()
        if fr.ndim == 1:
            fr = np.broadcast_to(fr, (g.n_components, g.n_sizes))
        return (float(mass_kg) * shares[:, None, None] * fr[:, :, None] * self.operators.pristine).ravel()

    def integrate(self, w0, t_end_s, times_s=None, rtol=1e-6, atol_relative=1e-12):
        """Hold-up and product from ``w0`` (state vector, kg) to ``t_end_s``, at ``times_s`` (default 50 points)."""
        if not t_end_s > 0:
            raise InputError(f"t_end_s = {t_end_s!r} is invalid: it must be > 0 (s)")
        g = self.grid
        n = g.n_states
        m = self.accumulators.shape[0]
        times = np.linspace(0.0, t_end_s, 51) if times_s is None else np.asarray(times_s, float)
        w0 = np.asarray(w0, float)
        y0 = np.concatenate([w0, np.zeros(m)])
        scale = max(float(w0.sum()), float(self.feed_rate.sum()) * t_end_s, 1e-30)
        acc = self.accumulators

        def fun(t, y):
            w = y[:n]
            return np.concatenate([self.derivative(w), acc @ w])

        def jac(t, y):
            out = np.zeros((n + m, n + m))
            out[:n, :n] = self.jacobian(y[:n])
            out[n:, :n] = acc
            return out

        sol = solve_ivp(fun, (0.0, float(t_end_s)), y0, method="BDF", jac=jac, t_eval=times, rtol=rtol,
                        atol=atol_relative * scale)
        if not sol.success:
            raise RuntimeError(f"the population balance did not integrate: {sol.message}")
        return self._trajectory(sol.t, sol.y.T)

    def _trajectory(self, t, y):
        g = self.grid
        C, N, J = g.shape
        n = g.n_states
        w = np.clip(y[:, :n], 0.0, None).reshape((-1,) + g.shape)
        a = y[:, n:]
        return PbmTrajectory(g, np.asarray(t), w, a[:, : C * N].reshape(-1, C, N),
                             a[:, C * N: C * N + C * J].reshape(-1, C, J), a[:, C * N + C * J:].reshape(-1, C, N),
                             float(self.feed_rate.sum()) * np.asarray(t))

    def steady_state(self, w_bed_guess_kg=None, tol=1e-12, max_iter=60):
        """The steady hold-up (state vector, kg): dw/dt = 0 with the feed and discharge of this model."""
        if self.feed_rate.sum() <= 0:
            raise InputError("a steady state needs a feed: this is a batch mill (feed rate 0)")
        sizes = self.grid.representative_size_mm
        idle = (np.abs(np.diag(self.fixed)) <= 0) & (self.feed_rate > 0) & ~self.bed_mask
        if np.any(idle):
            i = int(np.nonzero(idle)[0][0])
            c, k, _ = np.unravel_index(i, self.grid.shape)
            raise InputError(f"no steady state: {self.grid.components[c]} of {sizes[k]:.3g} mm is fed but neither "
                             "breaks nor leaves (check the grate aperture and the spectra)")

        def factor(wb):
            try:
                return _LinearSolver(-self.rate_matrix(wb), self._block)
            except np.linalg.LinAlgError:
                raise InputError("no steady state: some material is fed but neither breaks nor leaves") from None

        if not self.has_bed:
            return np.clip(factor(0.0).solve(self.feed_rate), 0.0, None)

        # W is the root of g(W) = W(w(W)) - W. Newton steps in ln W with the exact slope (A w = -f gives
        # dw/dW = -(-A)^-1 A_bed w / W^2: one LU per step), kept inside the bracket found so far (a step that
        # leaves it bisects it). g > 0 at every W means the beds cannot break the feed at any hold-up: the
        # mill fills up.
        x = float(w_bed_guess_kg) if w_bed_guess_kg and w_bed_guess_kg > 0 else 1.0
        lo, hi = 0.0, math.inf  # g(lo) > 0 > g(hi)
        for _ in range(max_iter):
            lu = factor(x)
            w = lu.solve(self.feed_rate)
            g = self.bed_mass(w) - x
            if abs(g) <= tol * x:
                return np.clip(w, 0.0, None)
            if g > 0:
                lo = max(lo, x)
            else:
                hi = min(hi, x)
            if hi < math.inf and lo > 0 and hi / lo - 1.0 <= tol:
                return np.clip(w, 0.0, None)
            dw = lu.solve(-(self.operators.bed @ w) / x**2)
            slope = x * (float(dw[self.bed_mask].sum()) - 1.0)  # dg / d ln W
            step = -g / slope if slope != 0 else math.copysign(math.log(10.0), g)
            x_new = x * math.exp(max(min(step, math.log(10.0)), -math.log(10.0))) if math.isfinite(step) else 10 * x
            if not lo < x_new < hi:
                x_new = math.sqrt(lo * hi) if (lo > 0 and hi < math.inf) else (10.0 * x if g > 0 else 0.1 * x)
            if hi == math.inf and x_new > 1e15:
                break
            x = x_new
        if hi == math.inf:
            raise BedsOverloaded(f"no steady state: the sub-DEM hold-up grows without bound ({x:.3g} kg and rising): "
                                 "the captured beds cannot break what is fed; lower the feed rate")
        raise RuntimeError(f"the steady state did not converge in {max_iter} steps of the sub-DEM hold-up")

    # ------------------------------------------------------------------ reports
    def apparent_breakage_rates(self, w):
        """(C, N) rates (1/s) at which each size class's mass leaves to finer sizes, by mechanism.

        Returns dict body, bed, surface: sum_j loss_ij w_ij / sum_j w_ij (bed rates divided by W).
        """
        g = self.grid
        w = np.asarray(w, float).reshape(g.shape)
        ops = self.operators
        wb = self.bed_mass(w.ravel())
        per = {"body": ops.body_loss, "bed": ops.bed_loss / wb if wb > 0 else 0.0 * ops.bed_loss,
               "surface": ops.surface_loss}
        mass = w.sum(axis=2)
        out = {}
        with np.errstate(invalid="ignore", divide="ignore"):
            for k, loss in per.items():
                out[k] = np.where(mass > 0, (loss.reshape(g.shape) * w).sum(axis=2) / mass, np.nan)
        return out


def _block_lower_triangular(matrix, block):
    """Whether ``matrix`` has no entry above its diagonal blocks of size ``block``."""
    n = matrix.shape[0]
    return not any(np.any(matrix[k:k + block, k + block:]) for k in range(0, n, block))


class _LinearSolver:
    """Solves M x = b for a steady state: by forward substitution over the diagonal blocks when M is block
    lower triangular (``block`` given; O(n^2) instead of the O(n^3) of a dense LU), else by a dense LU.

    Raises numpy's LinAlgError when M is singular (a state that neither breaks nor leaves).
    """

    def __init__(self, matrix, block=None):
        from scipy.linalg import lu_factor

        self.matrix = matrix
        self.block = block
        n = matrix.shape[0]
        if block is None:
            self.factors = [lu_factor(matrix, check_finite=False)]
        else:
            self.factors = [lu_factor(matrix[k:k + block, k:k + block], check_finite=False)
                            for k in range(0, n, block)]
        if any(np.any(np.diag(lu) == 0) or not np.all(np.isfinite(np.diag(lu))) for lu, _ in self.factors):
            raise np.linalg.LinAlgError("singular rate matrix")

    def solve(self, rhs):
        from scipy.linalg import lu_solve

        if self.block is None:
            return lu_solve(self.factors[0], rhs, check_finite=False)
        b = self.block
        x = np.empty_like(np.asarray(rhs, float))
        for q, lu in enumerate(self.factors):
            k = q * b
            x[k:k + b] = lu_solve(lu, rhs[k:k + b] - self.matrix[k:k + b, :k] @ x[:k], check_finite=False)
        return x
