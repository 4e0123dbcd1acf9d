"""The report tables of Goswami and Peshkin: the region against the paper (Section 4.2) and
the dominant fraction of the PSD cone (Section 2.4)."""

from __future__ import annotations


import pandas as pd

from ocsuite import document

def _known(r: pd.Series, name: str) -> bool:
    """Whether a row carries a metric (rows of an earlier formulation version may not)."""
    return f"metric_{name}" in r and pd.notna(r[f"metric_{name}"])


def region_table(frame: pd.DataFrame) -> list:
    """Fig. 10: what the paper says of the region against what the suite finds."""
    rows = []
    verified = frame[frame.verified].sort_values(["instance", "backend", "settings", "repeat"])
    for _, r in verified.drop_duplicates(["instance", "backend"]).iterrows():  # its first settings and repeat
        rows.append([r.instance, r.backend,
                     "inside the band between the left and right cylinder axes",
                     f"{100 * r.metric_region_between_side_axes:.1f}% of region points inside the band (width {r.metric_side_axes_width:.4f})"])
        if _known(r, "parallelogram_low"):
            shape = (f"mismatch with the parallelogram whose middle-parallel lines the geometry puts at "
                     f"{r.metric_parallelogram_low:.4f} and {r.metric_parallelogram_high:.4f} from the middle axis: "
                     f"{100 * r.metric_parallelogram_mismatch:.1f}% of its points; the region reaches "
                     f"{r.metric_middle_line_low:.4f} and {r.metric_middle_line_high:.4f}")
        else:  # lines fitted to the region's extremes
            shape = (f"mismatch with that parallelogram {100 * r.metric_parallelogram_mismatch:.1f}% of its points; "
                     f"middle-parallel lines at {r.metric_middle_line_low:.4f} and {r.metric_middle_line_high:.4f} from the middle axis")
        rows.append([r.instance, r.backend, "a parallelogram: the two axes and two lines parallel to the middle cylinder", shape])
        sharp = (f"every region point stays dominant up to gamma = {r.metric_family_gamma_max:.6g}, not beyond; "
                 if _known(r, "family_gamma_max") else "")
        rows.append([r.instance, r.backend,
                     "eq. 19 (beta diag(3, 1, gamma), 0 <= gamma <= 8) covers the region",
                     f"closed form for every gamma in [{r.metric_family_gamma_low:g}, {r.metric_family_gamma_high:g}] with "
                     f"diag({r.metric_family_a:g}, {r.metric_family_b:g}, gamma): {int(r.metric_family_lp_mismatch)} grid points "
                     f"differ from the LP region; {sharp}at gamma = 0 exactly every point qualifies (the diagonal is singular)"])
    return [document.table("accommodation_region-paper", ["instance", "backend", "paper (Section 4.2)", "suite"], rows)]


def cone_table(frame: pd.DataFrame) -> list:
    """Section 2.4: the dominant fraction of the PSD cross-section, exact and sampled."""
    from ocsuite.problems.accommodation.model import dominant_fraction_exact, dominant_fraction_sample

    rows = []
    for n in range(2, 7):
        tilt = 0.0 if n <= 4 else 3.5
        estimate, low, high = dominant_fraction_sample(n, 400_000, seed=n, tilt=tilt)
        exact = dominant_fraction_exact(n)
        rows.append([str(n), f"{exact:.6g}", f"{estimate:.6g}", f"[{low:.6g}, {high:.6g}]",
                     "yes" if low <= exact <= high else "no", "uniform" if not tilt else f"det^{tilt:g} importance"])
    return [document.table("inverse_accommodation-cones", ["n", "exact 1/Gamma_n((n+1)/2)", "sampled", "95% interval",
                                                           "exact inside", "sampler"], rows)]
