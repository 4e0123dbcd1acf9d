"""``ocsuite list --profiles``: per backend one block, per settings profile one line with the
factor on the verification tolerances and the solver options."""

from tests.conftest import run_cli


def _blocks(text: str) -> dict[str, list[str]]:
    blocks: dict[str, list[str]] = {}
    for line in text.splitlines():
        if line.startswith("  ") and not line.startswith("    "):
            current = blocks.setdefault(line.strip(), [])
        elif line.startswith("    "):
            current.append(line)
    return blocks


def test_list_profiles_prints_each_backends_options_and_tolerance_scale():
    proc = run_cli("list", "--profiles")
    assert proc.returncode == 0, proc.stderr
    blocks = _blocks(proc.stdout)
    assert blocks["casadi-ipopt"] == [
        "    default        tolerances x1      ipopt.tol=1e-08 ipopt.constr_viol_tol=1e-07 ipopt.max_iter=500",
        "    high_accuracy  tolerances x0.001  ipopt.tol=1e-11 ipopt.constr_viol_tol=1e-10 ipopt.max_iter=2000",
    ]
    assert blocks["qpsolvers-daqp"] == [
        "    default        tolerances x10000  (no options: the solver's defaults)",
        "    high_accuracy  tolerances x0.1    primal_tol=1e-10 dual_tol=1e-10",
    ]
    # nested options print as {key=value, ...}; every backend has a line per profile, aligned
    assert "qpsol_options={printLevel=none, error_on_fail=False}" in blocks["casadi-sqpmethod"][0]
    assert all(len(lines) == 2 for lines in blocks.values())
    columns = {line.index("tolerances") for lines in blocks.values() for line in lines}
    assert len(columns) == 1


def test_list_profiles_and_suites_are_one_or_the_other():
    proc = run_cli("list", "--profiles", "--suites")
    assert proc.returncode == 2 and "not allowed with argument" in proc.stderr
