"""Centre-of-accommodation region of the planar wrist (Goswami and Peshkin, Section 4.2, Fig. 10).

A task point (t_x, t_y) (platform frame) belongs to the region when some positive
diagonal task-space matrix A_t = diag(d) gives a dominant joint-space matrix
A_j = J diag(d) J^T (eq. 16). Per grid point that is an LP (kind ``lp-batch``):

    max t  s.t.  A_ii(d) - sum_{m != i} s_im >= t,  s_im >= |A_im(d)|,  d_k >= t,
                 d_1 + d_2 + d_3 = 1,  d >= 0,  -1 <= t <= 1,

and the point is in the region when t > 0. For the fixed family of eq. 19,
A_t = beta diag(3, 1, gamma), a vectorised closed form (:func:`family_region`) finds the
points where every gamma of a range gives a dominant A_j = 3 M_x + M_y + gamma M_theta
(eqs. 21-23). gamma = 0 itself is excluded: diag(3, 1, 0) is not positive definite and
gives a dominant (boundary) A_j at every point, so the range starts just above 0.

The sharp end of eq. 19's range: each row margin of A_j(gamma) is a concave, piecewise
linear function of gamma, so every point has a largest gamma* with A_j dominant for all
gamma in (0, gamma*] (:func:`family_gamma_max`, in closed form); the smallest gamma* over
the LP region is the largest upper end eq. 19 can have.

The paper's description of the region (Fig. 10): the parallelogram bounded by the axes
of the left and right cylinders (lines EC, FB) and by two lines parallel to the middle
cylinder (EB, CF). The geometry fixes those two lines (:func:`paper_parallelogram`).
Verification re-checks every LP answer with the model and measures the region against
that parallelogram.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from ocsuite.problems.accommodation import model
from ocsuite.problems.base import Problem
from ocsuite.errors import InputError
from ocsuite.formulation import LPBatch, Verification
from ocsuite.problems.instances import Instance, check_count, file_schema, key_path, merged_instances

NAME = "accommodation_region"
# bump when the model, a formulation or the verification changes: rows carry it in formulation_version
FORMULATION_VERSION = 2
MOTION_KIND = "none"
PAIRS = ((0, 1), (0, 2), (1, 2))
REGION_T = 1e-9

_axis = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
INSTANCE_PROPERTIES = {
    "name": {"type": "string", "minLength": 1},
    "description": {"type": "string"},
    "grid": {"type": "object", "additionalProperties": False, "required": ["x", "y"],
             "properties": {"x": _axis, "y": _axis}},
    "closed_form_grid": {"type": "object", "additionalProperties": False, "required": ["x", "y"],
                         "properties": {"x": _axis, "y": _axis}},
    "family_diagonal": {"type": "array", "items": {"type": "number", "minimum": 0}, "minItems": 2, "maxItems": 2},
    "family_gamma_range": {"type": "array", "items": {"type": "number", "exclusiveMinimum": 0}, "minItems": 2, "maxItems": 2},
    "tolerances": {"type": "object", "additionalProperties": False, "required": ["lp"],
                   "properties": {"lp": {"type": "number", "exclusiveMinimum": 0}}},
}
SCHEMA = file_schema(NAME, INSTANCE_PROPERTIES)


def _check_axis(spec, source, where) -> None:
    start, stop, count = spec
    if count != int(count) or count < 2:
        raise InputError(f"{source}: {key_path(where)}: expected [start, stop, count] with a whole count >= 2")
    if not start < stop:
        raise InputError(f"{source}: {key_path(where)}: expected start < stop, got [{start}, {stop}] (reversed range)")


def expand(doc: dict, source: str) -> list[Instance]:
    out: list[Instance] = []
    for where, raw, inst in merged_instances(doc, source, ("grid", "tolerances")):
        for table in ("grid", "closed_form_grid"):
            if table in inst:
                for axis in ("x", "y"):
                    _check_axis(inst[table][axis], source, where + [table, axis])
                check_count(source, where + [table], int(inst[table]["x"][2]) * int(inst[table]["y"][2]), "points")
        low, high = inst.get("family_gamma_range", [0.01, 8.0])
        if not low < high:
            raise InputError(f"{source}: {key_path(where + ['family_gamma_range'])}: expected low < high, got [{low}, {high}] (reversed range)")
        out.append(Instance(NAME, raw["name"], {
            "grid": inst["grid"], "closed_form_grid": inst.get("closed_form_grid", inst["grid"]),
            "family_diagonal": inst.get("family_diagonal", [3.0, 1.0]),
            "family_gamma_range": [float(low), float(high)],
            "tolerances": inst["tolerances"], "description": inst.get("description", ""),
        }, source))
    return out


def formulations(instance: Instance) -> list[str]:
    return ["lp"]


def formulation_kinds(formulation: str) -> frozenset[str]:
    return frozenset({"lp-batch"})


def formulation_key(instance: Instance, formulation: str) -> str:
    return f"{NAME}:{instance.source}:{instance.name}"


def objective_sense(instance: Instance) -> str:
    return "max"


def grid(spec: dict) -> tuple[np.ndarray, np.ndarray]:
    xs = np.linspace(*spec["x"][:2], int(spec["x"][2]))
    ys = np.linspace(*spec["y"][:2], int(spec["y"][2]))
    return np.meshgrid(xs, ys)


def _outer_terms(t_x: float, t_y: float) -> np.ndarray:
    """A_j(d) = sum_k d_k J_k J_k^T (J_k the k-th column of J): the three (3, 3) terms."""
    J = model.planar_wrist_jacobian(t_x, t_y)
    return np.einsum("ik,jk->kij", J, J)


def point_lp(t_x: float, t_y: float) -> dict:
    """The LP of the module docstring at one point; variables (d_1..3, s_12, s_13, s_23, t)."""
    outer = _outer_terms(t_x, t_y)
    rows, rhs = [], []
    for i in range(3):
        row = np.zeros(7)
        row[:3] = -outer[:, i, i]
        for p, pair in enumerate(PAIRS):
            if i in pair:
                row[3 + p] = 1.0
        row[6] = 1.0
        rows.append(row)
        rhs.append(0.0)
    for p, (a, b) in enumerate(PAIRS):
        for sign in (1.0, -1.0):
            row = np.zeros(7)
            row[:3] = sign * outer[:, a, b]
            row[3 + p] = -1.0
            rows.append(row)
            rhs.append(0.0)
    for k in range(3):
        row = np.zeros(7)
        row[k], row[6] = -1.0, 1.0
        rows.append(row)
        rhs.append(0.0)
    c = np.zeros(7)
    c[6] = -1.0
    return {"c": c, "A_ub": np.array(rows), "b_ub": np.array(rhs),
            "A_eq": np.array([[1.0, 1.0, 1.0, 0, 0, 0, 0]]), "b_eq": np.array([1.0]),
            "bounds": [(0.0, None)] * 6 + [(-1.0, 1.0)]}


def build(instance: Instance, formulation: str) -> LPBatch:
    X, Y = grid(instance.data["grid"])
    return LPBatch(key=formulation_key(instance, formulation),
                   problems=[point_lp(x, y) for x, y in zip(X.ravel(), Y.ravel())])


def data(instance: Instance, formulation: str) -> None:
    return None


def family_region(t_x: np.ndarray, t_y: np.ndarray, diagonal=(3.0, 1.0), gamma_range=(0.01, 8.0)) -> np.ndarray:
    """Closed form: where A_j of diag(a, b, gamma) is dominant for every gamma in the range.

    A_j = a M_x + b M_y + gamma M_theta (eqs. 21-23); each row's dominance margin is concave
    in gamma (a linear term minus absolute values of linear terms), so it is >= 0 on the
    whole range exactly when it is >= 0 at both ends."""
    Mx, My, Mt = model.planar_family_matrices(t_x, t_y)
    ok = np.ones(np.shape(t_x), dtype=bool)
    for gamma in gamma_range:
        A = diagonal[0] * Mx + diagonal[1] * My + gamma * Mt
        margins = 2.0 * np.diagonal(A, axis1=-2, axis2=-1) - np.abs(A).sum(axis=-1)
        ok &= np.all(margins >= -1e-12, axis=-1)
    return ok


def family_gamma_max(t_x: np.ndarray, t_y: np.ndarray, diagonal: tuple[float, float] = (3.0, 1.0)) -> np.ndarray:
    """gamma* per point: the largest gamma with A_j = a M_x + b M_y + g M_theta (eqs. 21-23)
    dominant for every g in (0, gamma*] (inf: every gamma; 0: none).

    A row margin is P_ii + g Q_ii - sum_m |P_im + g Q_im| (P = a M_x + b M_y, Q = M_theta),
    the minimum over sign choices sigma_m of the lines (P_ii - sum sigma_m P_im)
    + g (Q_ii - sum sigma_m Q_im). With every margin >= 0 at g = 0 (diag(a, b, 0) gives a
    dominant A_j everywhere), gamma* is the smallest root p / -q of a falling line."""
    Mx, My, Mt = model.planar_family_matrices(t_x, t_y)
    P = diagonal[0] * Mx + diagonal[1] * My
    n = P.shape[-1]
    tol = 1e-12 * max(1.0, float(np.abs(P).max()))
    out = np.full(np.shape(P)[:-2], np.inf)
    for i in range(n):
        others = [m for m in range(n) if m != i]
        for signs in itertools.product((1.0, -1.0), repeat=n - 1):
            p = P[..., i, i] - sum(sg * P[..., i, m] for sg, m in zip(signs, others))
            q = Mt[..., i, i] - sum(sg * Mt[..., i, m] for sg, m in zip(signs, others))
            with np.errstate(divide="ignore", invalid="ignore"):
                root = np.where(q < 0, np.maximum(p, 0.0) / -q, np.inf)
            out = np.minimum(out, np.where(p < -tol, 0.0, root))
    return out


def band_coordinates(t_x: np.ndarray, t_y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(s_side, s_middle, width): s_side is the signed distance from the left cylinder's axis
    across to the right one's (the two are parallel; the right axis is at ``width``),
    s_middle the coordinate across the middle cylinder's axis."""
    (p1, l1), (p2, l2), (p3, _) = model.planar_cylinder_axes()
    n1 = np.array([l1[1], -l1[0]])
    n2 = np.array([l2[1], -l2[0]])
    width = float(n1 @ (p3 - p1))
    s_side = (t_x - p1[0]) * n1[0] + (t_y - p1[1]) * n1[1]
    s_middle = (t_x - p2[0]) * n2[0] + (t_y - p2[1]) * n2[1]
    return s_side, s_middle, width


def paper_parallelogram() -> tuple[float, float, float]:
    """Fig. 10's parallelogram in band coordinates, from the wrist's geometry alone:
    (width, low, high) with 0 <= s_side <= width (the side cylinders' axes EC, FB) and
    low <= s_middle <= high (EB, CF, parallel to the middle axis AD).

    EB and CF pass through the right cylinder's platform joint r_3 and the left cylinder's
    base joint b_1, the wrist's two joints off the middle axis, each other's image under its
    half-turn about the middle cylinder's midpoint: sin 60 on either side of the axis (the
    unit platform times the sine of its 60 degrees to the middle cylinder)."""
    _, (r2, l2), (r3, _) = model.planar_cylinder_axes()
    b1 = model.planar_base_joints()[0]
    _, _, width = band_coordinates(np.array(0.0), np.array(0.0))
    n2 = np.array([l2[1], -l2[0]])
    ends = sorted((float(n2 @ (r3 - r2)), float(n2 @ (b1 - r2))))
    return width, ends[0], ends[1]


def compare_with_paper(X: np.ndarray, Y: np.ndarray, region: np.ndarray) -> dict:
    """How the region compares with Fig. 10's parallelogram (:func:`paper_parallelogram`);
    ``middle_line_low/high`` are the region's own extremes across the middle axis."""
    s_side, s_middle, width = band_coordinates(X, Y)
    _, low, high = paper_parallelogram()
    step = max(np.diff(X[0]).max(), np.diff(Y[:, 0]).max())
    geometry = {"side_axes_width": width, "parallelogram_low": low, "parallelogram_high": high}
    if not region.any():
        return {"region_between_side_axes": math.nan, "parallelogram_mismatch": math.nan,
                "middle_line_low": math.nan, "middle_line_high": math.nan, **geometry}
    inside_band = (s_side >= -step) & (s_side <= width + step)
    parallelogram = (s_side >= 0) & (s_side <= width) & (s_middle >= low) & (s_middle <= high)
    return {
        "region_between_side_axes": float(inside_band[region].mean()),
        "side_axes_touched": float(min(s_side[region].min() - 0.0, width - s_side[region].max())),
        "parallelogram_mismatch": float(np.sum(region != parallelogram) / max(1, np.sum(parallelogram))),
        "middle_line_low": float(s_middle[region].min()),
        "middle_line_high": float(s_middle[region].max()),
        **geometry,
    }


def motion(instance: Instance, formulation: str, x: np.ndarray) -> None:
    return None


def score_motion(instance: Instance, formulation: str, x: np.ndarray, trajectory) -> dict:
    return {}


def verify(instance: Instance, formulation: str, x: np.ndarray) -> Verification:
    d = instance.data
    X, Y = grid(d["grid"])
    answers = np.asarray(x, dtype=float).reshape(-1, 7)
    tol = d["tolerances"]["lp"]
    violations = []
    for (tx, ty), v in zip(zip(X.ravel(), Y.ravel()), answers):
        diag, t = v[:3], v[6]
        if not np.all(np.isfinite(v)):
            violations.append(math.inf)
            continue
        A_j = model.inverse_accommodation(np.diag(diag), model.planar_wrist_jacobian(tx, ty))
        violations.append(max(0.0, t - float(np.min(model.dominance_margins(A_j))), t - float(diag.min()),
                              abs(diag.sum() - 1.0), float(-diag.min())))
    t_values = answers[:, 6].reshape(X.shape)
    region = t_values > REGION_T
    family = family_region(X, Y, d["family_diagonal"], d["family_gamma_range"])
    CX, CY = grid(d["closed_form_grid"])
    family_fine = family_region(CX, CY, d["family_diagonal"], d["family_gamma_range"])
    cell = float(np.diff(X[0]).mean() * np.diff(Y[:, 0]).mean())
    metrics = {
        "grid_points": int(region.size),
        "region_points": int(region.sum()),
        "region_area": float(region.sum() * cell),
        "family_region_points": int(family.sum()),
        "family_outside_lp_region": int(np.sum(family & ~region)),
        "family_lp_mismatch": int(np.sum(family != region)),
        "family_a": float(d["family_diagonal"][0]), "family_b": float(d["family_diagonal"][1]),
        "family_gamma_low": float(d["family_gamma_range"][0]), "family_gamma_high": float(d["family_gamma_range"][1]),
        "family_fine_region_fraction": float(family_fine.mean()),
        "family_gamma_max": float(family_gamma_max(X, Y, d["family_diagonal"])[region].min()) if region.any() else math.nan,
        "lp_violation": float(max(violations)),
        **compare_with_paper(X, Y, region),
    }
    metrics.update({f"family_{k}": v for k, v in compare_with_paper(CX, CY, family_fine).items()})
    return Verification(
        verified=bool(max(violations) <= tol), objective=metrics["region_area"],
        primal_residual=float(max(violations)), metrics=metrics,
        artifacts={"x": X, "y": Y, "t": t_values, "family": family, "cx": CX, "cy": CY, "family_fine": family_fine},
    )


class AccommodationRegion(Problem):
    name = NAME
    formulation_version = FORMULATION_VERSION
    motion_kind = MOTION_KIND
    schema = SCHEMA
    instance_files = ("accommodation_region.toml",)
    smoke_instance = "planar-coarse"
    package_dir = Path(__file__).resolve().parent
    paper = "Goswami and Peshkin (1999), Section 4.2"
    expand = staticmethod(expand)
    formulations = staticmethod(formulations)
    formulation_key = staticmethod(formulation_key)
    objective_sense = staticmethod(objective_sense)
    build = staticmethod(build)

    formulation_kinds = staticmethod(formulation_kinds)

    def data(self, instance, formulation, reference=None):
        return data(instance, formulation)

    def verify(self, instance, formulation, x, data=None):
        return verify(instance, formulation, x)

    def size(self, instance):
        grid = instance.data["grid"]
        return float(grid["x"][2] * grid["y"][2])  # LPs in the grid

    def claims(self):
        from ocsuite.problems.accommodation.claims import REGION_CLAIMS

        return REGION_CLAIMS

    def report_blocks(self, frame):
        from ocsuite.document import Heading
        from ocsuite.problems.accommodation.report import region_table

        return [Heading(3, "Paper and suite"), *region_table(frame)]

    def figures(self, frame, run_dir, out_dir):
        from ocsuite.problems.accommodation.figures import accommodation_region

        return accommodation_region(frame, run_dir, out_dir)


PROBLEM = AccommodationRegion()
