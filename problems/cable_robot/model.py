"""Planar elastic mobile cable robot (Zhou et al., Section II).

Three cables, each in series with a linear spring, pull a point-mass end-effector
``x_e``. On side ``i`` of an equilateral triangle of tracks two sliders travel:
``l_i1`` holds the cable end and ``l_i2`` carries the idler pulley ``b_i`` from
which the cable runs straight to the end-effector.

Conventions: units mm, N, N/mm; the triangle is centred at the
origin with vertices V1, V2, V3 at polar angles 210, 330 and 90 degrees; side i
runs from V_i to V_{i+1} with unit direction e_i; sliders are an array ``l`` of
shape (3, 2), row i = (l_i1, l_i2) measured from V_i along e_i.

The cable kernels (:func:`cable_state`, :func:`stiffness_entries`) are written
with elementwise arithmetic and an injected ``sqrt`` so that the same equations
serve the numeric model here and the CasADi formulations of the problems.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

PAPER_SIDE_DISTANCE_MM = 254.0
PAPER_SLIDER_RANGE_MM = (40.0, 320.0)
PAPER_REST_LENGTH_MM = (700.0, 700.0, 690.0)
PAPER_SPRING_RATE_N_PER_MM = (0.046, 0.055, 0.088)
PAPER_MAX_EXTENSION_MM = 100.0
VERTEX_ANGLES_DEG = (210.0, 330.0, 90.0)


def cable_state(pulley_x, pulley_y, x_e, y_e, l1, l2, rest_length, spring_rate, sqrt: Callable):
    """Per-cable geometry and tension, elementwise over cables.

    Returns ``(d, u_x, u_y, delta, f)``:
    d_i = |b_i - x_e|, u_i = (b_i - x_e)/d_i (unit vector towards the pulley),
    rho_i = l_i1 + l_i2 + d_i (eq. 4), delta_i = rho_i - l0_i and f_i = k_i delta_i (eq. 3).
    """
    dx = pulley_x - x_e
    dy = pulley_y - y_e
    d = sqrt(dx * dx + dy * dy)
    delta = l1 + l2 + d - rest_length
    return d, dx / d, dy / d, delta, spring_rate * delta


def stiffness_entries(d, u_x, u_y, f, spring_rate):
    """Per-cable contributions (K_xx, K_xy, K_yy) to the stiffness of eq. 6.

    K = sum_i k_i u_i u_i^T + (f_i / d_i)(I - u_i u_i^T): the elastic term P K_s P^T
    plus the geometric term -dP/dx_e f of eq. 6 written per cable.
    """
    g = f / d
    return (
        spring_rate * u_x * u_x + g * (1.0 - u_x * u_x),
        (spring_rate - g) * u_x * u_y,
        spring_rate * u_y * u_y + g * (1.0 - u_y * u_y),
    )


def _as_array(value: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a numeric array of shape {shape}") from None
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values")
    return arr


@dataclass(frozen=True)
class CableRobot:
    """Geometry and springs of the elastic mobile cable robot (Section IV-B)."""

    side_distance: float
    rest_lengths: np.ndarray
    spring_rates: np.ndarray
    slider_range: tuple[float, float]
    max_extension: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.side_distance) and self.side_distance > 0):
            raise ValueError("side_distance: expected a positive finite length")
        object.__setattr__(self, "rest_lengths", _as_array(self.rest_lengths, "rest_lengths", (3,)))
        object.__setattr__(self, "spring_rates", _as_array(self.spring_rates, "spring_rates", (3,)))
        lo, hi = _as_array(self.slider_range, "slider_range", (2,))
        if not lo < hi:
            raise ValueError("slider_range: expected [min, max] with min < max")
        object.__setattr__(self, "slider_range", (float(lo), float(hi)))
        if np.any(self.rest_lengths <= 0):
            raise ValueError("rest_lengths: expected positive lengths")
        if np.any(self.spring_rates <= 0):
            raise ValueError("spring_rates: expected positive spring rates")
        if not (np.isfinite(self.max_extension) and self.max_extension > 0):
            raise ValueError("max_extension: expected a positive finite length")
        # (V_i, e_i) once, for the batched methods (which run many times per motion)
        object.__setattr__(self, "_frame", (self.vertices, self.side_directions))

    @classmethod
    def from_paper(cls) -> "CableRobot":
        """The robot of Section IV-B: 254 mm centre-to-side, sliders in [40, 320] mm,
        l0 = [700, 700, 690] mm, k = [0.046, 0.055, 0.088] N/mm, extension <= 100 mm."""
        return cls(
            side_distance=PAPER_SIDE_DISTANCE_MM,
            rest_lengths=np.array(PAPER_REST_LENGTH_MM),
            spring_rates=np.array(PAPER_SPRING_RATE_N_PER_MM),
            slider_range=PAPER_SLIDER_RANGE_MM,
            max_extension=PAPER_MAX_EXTENSION_MM,
        )

    @classmethod
    def from_config(cls, robot: Mapping[str, Any]) -> "CableRobot":
        """Build from the ``[robot]`` table of an instance file."""
        return cls(
            side_distance=float(robot["side_distance_mm"]),
            rest_lengths=np.asarray(robot["rest_length_mm"], dtype=float),
            spring_rates=np.asarray(robot["spring_rate_N_per_mm"], dtype=float),
            slider_range=tuple(robot["slider_range_mm"]),
            max_extension=float(robot["max_extension_mm"]),
        )

    # -- geometry ---------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """V1, V2, V3 (3, 2): circumradius 2 x side distance, polar angles 210, 330, 90 deg."""
        angles = np.deg2rad(VERTEX_ANGLES_DEG)
        radius = 2.0 * self.side_distance
        return radius * np.column_stack([np.cos(angles), np.sin(angles)])

    @property
    def side_directions(self) -> np.ndarray:
        """Unit vectors e_i from V_i to V_{i+1} (3, 2)."""
        v = self.vertices
        e = np.roll(v, -1, axis=0) - v
        return e / np.linalg.norm(e, axis=1, keepdims=True)

    @property
    def side_length(self) -> float:
        return float(2.0 * self.side_distance * np.sqrt(3.0))

    def pulleys(self, l: Any) -> np.ndarray:
        """Idler pulley positions b_i = V_i + l_i2 e_i (3, 2)."""
        l = _as_array(l, "l", (3, 2))
        return self.vertices + l[:, 1:2] * self.side_directions

    def _cables(self, l: Any, x_e: Any):
        l = _as_array(l, "l", (3, 2))
        x_e = _as_array(x_e, "x_e", (2,))
        b = self.vertices + l[:, 1:2] * self.side_directions
        return cable_state(
            b[:, 0], b[:, 1], x_e[0], x_e[1], l[:, 0], l[:, 1],
            self.rest_lengths, self.spring_rates, np.sqrt,
        )

    # -- kinetostatics ------------------------------------------------------------
    def extensions(self, l: Any, x_e: Any) -> np.ndarray:
        """Spring extensions delta_i = rho_i - l0_i (eqs. 3-4), mm (3,)."""
        return self._cables(l, x_e)[3]

    def tensions(self, l: Any, x_e: Any) -> np.ndarray:
        """Cable tensions f_i = k_i delta_i (eq. 3), N (3,)."""
        return self._cables(l, x_e)[4]

    def net_force(self, l: Any, x_e: Any, w: Any = (0.0, 0.0)) -> np.ndarray:
        """Net force on the end-effector F = sum_i f_i u_i + w (2,); eq. 1 is F = 0."""
        w = _as_array(w, "w", (2,))
        _, ux, uy, _, f = self._cables(l, x_e)
        return np.array([np.sum(f * ux), np.sum(f * uy)]) + w

    def stiffness(self, l: Any, x_e: Any) -> np.ndarray:
        """Cartesian stiffness K_x of eq. 6 (2, 2); equals -dF/dx_e at fixed sliders."""
        d, ux, uy, _, f = self._cables(l, x_e)
        kxx, kxy, kyy = stiffness_entries(d, ux, uy, f, self.spring_rates)
        return np.array([[kxx.sum(), kxy.sum()], [kxy.sum(), kyy.sum()]])

    def held_stiffness(self, l: Any, x_e: Any) -> np.ndarray:
        """K of eq. 6 (2, 2) with the end-effector held at ``x_e``, in equilibrium or not.

        A slack spring (delta_i <= 0) carries no tension and adds no stiffness, so only the
        taut cables count; where every cable is taut this is :meth:`stiffness`.
        """
        d, ux, uy, delta, f = self._cables(l, x_e)
        taut = delta > 0
        kxx, kxy, kyy = (float(np.sum(np.where(taut, e, 0.0)))
                         for e in stiffness_entries(d, ux, uy, f, self.spring_rates))
        return np.array([[kxx, kxy], [kxy, kyy]])

    def forward(self, l: Any, x_guess: Any, w: Any = (0.0, 0.0), tol: float = 1e-10,
                max_iter: int = 50) -> np.ndarray:
        """Forward kinetostatics: the end-effector position where F(x_e) = 0 (eq. 1).

        Newton's method from ``x_guess`` with Jacobian dF/dx_e = -K and a backtracking
        line search on |F|. Raises ``RuntimeError`` when no equilibrium is found.
        """
        l = _as_array(l, "l", (3, 2))
        x = _as_array(x_guess, "x_guess", (2,)).copy()
        w = _as_array(w, "w", (2,))
        force = self.net_force(l, x, w)
        for _ in range(max_iter):
            norm = np.linalg.norm(force)
            if norm <= tol:
                return x
            try:
                step = np.linalg.solve(self.stiffness(l, x), force)
            except np.linalg.LinAlgError:
                break
            alpha = 1.0
            while alpha > 1e-6:
                trial = x + alpha * step
                trial_force = self.net_force(l, trial, w)
                if np.linalg.norm(trial_force) < norm:
                    x, force = trial, trial_force
                    break
                alpha *= 0.5
            else:
                break
        if np.linalg.norm(force) <= tol:
            return x
        raise RuntimeError(
            f"forward kinetostatics: no equilibrium found from x_guess={x_guess} "
            f"(|F| = {np.linalg.norm(force):.3g} N)"
        )

    def forward_continued(self, l: Any, x_start: Any, w: Any = (0.0, 0.0), tol: float = 1e-10,
                          max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
        """Equilibria along a sampled slider motion l (M, 3, 2) by :meth:`forward` continued
        from sample to sample: the first from ``x_start``, each later one from the last
        equilibrium found. Returns ``(x (M, 2), converged (M,))``, NaN where none was found.
        The sample-by-sample reference of :meth:`forward_path`.
        """
        l = _as_batch(l)
        x = np.full((len(l), 2), np.nan)
        converged = np.zeros(len(l), dtype=bool)
        guess = _points(x_start, "x_start", 1)[0]
        for m in range(len(l)):
            try:
                x[m] = guess = self.forward(l[m], guess, w, tol, max_iter)
                converged[m] = True
            except RuntimeError:
                pass
        return x, converged

    # -- the same kinetostatics for M configurations at once ---------------------------
    # Row m of every result is what the single-configuration method above gives for
    # configuration m (the same operations, elementwise); the tests hold them equal.
    def _cables_batch(self, l: np.ndarray, x_e: np.ndarray):
        vertices, directions = self._frame
        b = vertices + l[:, :, 1:2] * directions
        return cable_state(
            b[..., 0], b[..., 1], x_e[:, 0:1], x_e[:, 1:2], l[..., 0], l[..., 1],
            self.rest_lengths, self.spring_rates, np.sqrt,
        )

    def extensions_batch(self, l: Any, x_e: Any) -> np.ndarray:
        """delta_i = rho_i - l0_i (eqs. 3-4) of M configurations: l (M, 3, 2), x_e (M, 2) -> (M, 3), mm."""
        l, x_e = _as_batch(l, x_e)
        return self._cables_batch(l, x_e)[3]

    def net_force_batch(self, l: Any, x_e: Any, w: Any = (0.0, 0.0)) -> np.ndarray:
        """F = sum_i f_i u_i + w (eq. 1) of M configurations: l (M, 3, 2), x_e (M, 2) -> (M, 2), N."""
        l, x_e = _as_batch(l, x_e)
        return self._net_force_batch(l, x_e, _as_array(w, "w", (2,)))

    def _net_force_batch(self, l: np.ndarray, x_e: np.ndarray, w: np.ndarray) -> np.ndarray:
        _, ux, uy, _, f = self._cables_batch(l, x_e)
        return np.column_stack([np.sum(f * ux, axis=1), np.sum(f * uy, axis=1)]) + w

    def stiffness_batch(self, l: Any, x_e: Any) -> np.ndarray:
        """K_x of eq. 6 of M configurations: l (M, 3, 2), x_e (M, 2) -> (M, 2, 2), N/mm."""
        l, x_e = _as_batch(l, x_e)
        return self._stiffness_batch(l, x_e)

    def _stiffness_batch(self, l: np.ndarray, x_e: np.ndarray) -> np.ndarray:
        d, ux, uy, _, f = self._cables_batch(l, x_e)
        kxx, kxy, kyy = (e.sum(axis=1) for e in stiffness_entries(d, ux, uy, f, self.spring_rates))
        return np.stack([np.column_stack([kxx, kxy]), np.column_stack([kxy, kyy])], axis=1)

    def forward_batch(self, l: Any, x_guess: Any, w: Any = (0.0, 0.0), tol: float = 1e-10,
                      max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`forward` for M configurations at once: l (M, 3, 2), x_guess (M, 2) or (2,).

        Each row runs the iteration of :meth:`forward` (Newton on eq. 1 with dF/dx_e = -K,
        backtracking on |F|, the same tolerance), all rows advancing together. Returns
        ``(x (M, 2), converged (M,))``; rows that did not converge are NaN.
        """
        l = _as_batch(l)
        count = len(l)
        x = _points(x_guess, "x_guess", count)
        w = _as_array(w, "w", (2,))
        force = self._net_force_batch(l, x, w)
        norm = np.linalg.norm(force, axis=1)
        failed = np.zeros(count, dtype=bool)
        for _ in range(max_iter):
            rows = np.flatnonzero((norm > tol) & ~failed)
            if not rows.size:
                break
            step, singular = _solve_2x2(self._stiffness_batch(l[rows], x[rows]), force[rows])
            failed[rows[singular]] = True
            keep = ~singular
            rows, step = rows[keep], step[keep]
            alpha = np.ones(len(rows))
            while rows.size:  # the line search of the rows that have not yet found a descent
                trial = x[rows] + alpha[:, None] * step
                trial_force = self._net_force_batch(l[rows], trial, w)
                trial_norm = np.linalg.norm(trial_force, axis=1)
                better = trial_norm < norm[rows]
                done = rows[better]
                x[done], force[done], norm[done] = trial[better], trial_force[better], trial_norm[better]
                alpha = alpha[~better] * 0.5
                rows, step = rows[~better], step[~better]
                gave_up = alpha <= 1e-6
                failed[rows[gave_up]] = True
                rows, step, alpha = rows[~gave_up], step[~gave_up], alpha[~gave_up]
        converged = norm <= tol
        x[~converged] = np.nan
        return x, converged

    def forward_path(self, l: Any, x_start: Any, w: Any = (0.0, 0.0), tol: float = 1e-10,
                     max_iter: int = 50) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`forward_continued` in two batches: equilibria (eq. 1) along a sampled
        slider motion l (M, 3, 2), the first sample's found from ``x_start``.

        The first batch finds every sample's equilibrium from the first sample's; the
        second runs the continuation's own iteration, each sample's Newton started from
        its predecessor's equilibrium (the first from ``x_start``), so that it stops where
        the continuation stops (a result that took a step moves with its guess only to
        second order). Where the guess already holds |F| <= tol the continuation takes no
        step and keeps the predecessor's own result, and where the batch fails it starts
        from the last equilibrium found: those samples are solved again, in order, by
        :meth:`forward` from the continuation's guess. Returns ``(x (M, 2), converged (M,))``,
        NaN where no equilibrium was found.
        """
        l = _as_batch(l)
        x = np.full((len(l), 2), np.nan)
        converged, idle = np.zeros(len(l), dtype=bool), np.zeros(len(l), dtype=bool)
        start, w = _points(x_start, "x_start", 1)[0], _as_array(w, "w", (2,))
        first, ok = self.forward_batch(l[:1], start, w, tol, max_iter)
        if len(l) and ok[0]:
            settled, found = self.forward_batch(l, first[0], w, tol, max_iter)
            guesses = np.vstack([start, settled[:-1]])
            rows = np.flatnonzero(np.concatenate([[True], found[:-1]]))
            x[rows], converged[rows] = self.forward_batch(l[rows], guesses[rows], w, tol, max_iter)
            idle[rows] = np.linalg.norm(self._net_force_batch(l[rows], guesses[rows], w), axis=1) <= tol
        for m in np.flatnonzero(idle | ~converged):
            found_before = np.flatnonzero(converged[:m])
            guess = x[found_before[-1]] if found_before.size else start
            try:
                x[m] = self.forward(l[m], guess, w, tol, max_iter)
                converged[m] = True
            except RuntimeError:
                x[m], converged[m] = np.nan, False
        return x, converged


def _as_float(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values")
    return arr


def _as_batch(l: Any, x_e: Any = None):
    """Sliders (M, 3, 2) (a flat (M, 6) is read row by row) and, if given, points (M, 2)."""
    l = _as_float(l, "l")
    if l.ndim == 2 and l.shape[1] == 6:
        l = l.reshape(-1, 3, 2)
    if l.ndim != 3 or l.shape[1:] != (3, 2):
        raise ValueError(f"l: expected shape (M, 3, 2), got {l.shape}")
    return l if x_e is None else (l, _points(x_e, "x_e", len(l)))


def _points(value: Any, name: str, count: int) -> np.ndarray:
    """One point (2,) for every configuration, or one each (count, 2), as a new (count, 2) array."""
    arr = _as_float(value, name)
    if arr.shape not in ((2,), (count, 2)):
        raise ValueError(f"{name}: expected shape (2,) or ({count}, 2), got {arr.shape}")
    return np.array(np.broadcast_to(arr, (count, 2)))


def _solve_2x2(K: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K^-1 F for a stack of 2 x 2 systems, with the rows whose K is singular flagged."""
    try:
        return np.linalg.solve(K, force[:, :, None])[:, :, 0], np.zeros(len(K), dtype=bool)
    except np.linalg.LinAlgError:  # rare: solve row by row to find which
        step, singular = np.zeros_like(force), np.zeros(len(K), dtype=bool)
        for m in range(len(K)):
            try:
                step[m] = np.linalg.solve(K[m], force[m])
            except np.linalg.LinAlgError:
                singular[m] = True
        return step, singular
