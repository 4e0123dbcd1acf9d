#!/usr/bin/env bash
# Mutation testing of the claims modules with mutmut (outside CI; see docs/mutation.md).
#
#   benchmarks/mutation.sh                         # friction, cable_robot and accommodation
#   benchmarks/mutation.sh friction cable_robot    # some of them
#   benchmarks/mutation.sh 'ocsuite.problems.cable_robot.claims.*[02468]0'   # mutmut names/patterns (a 5% sample)
#
# Needs mutmut in the virtualenv: .venv/bin/pip install -e '.[mutation]'.
# MUTMUT_CHILDREN (default 1) is the number of mutants tested at a time. MUTATION_REV=HEAD
# (any commit) stages that commit instead of the working tree, e.g. while files are edited.
#
# mutmut names a mutant after its file's path under src/, and the tests must import the
# mutated copy as ocsuite.problems.<paper>.claims, so the checkout's layout (problems/ is
# ocsuite.problems through package-dir) will not do: this stages a snapshot of the package
# as it is installed, mutants/src/ocsuite/{problems,solvers,benchmarks}, plus tests/ and
# pyproject.toml ([tool.mutmut]), and runs mutmut in mutants/, which puts mutants/mutants/
# first on sys.path. The modules named are re-tested in full on every run.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=${VENV:-$repo/.venv}
work=$repo/mutants
modules=("$@")
[ ${#modules[@]} -gt 0 ] || modules=(friction cable_robot accommodation)

src=$repo
if [ -n "${MUTATION_REV:-}" ]; then
    src=$(mktemp -d)
    trap 'rm -rf "$src"' EXIT
    echo "staging $(git -C "$repo" rev-parse --short "$MUTATION_REV")"
    git -C "$repo" archive "$MUTATION_REV" src problems solvers benchmarks tests | tar -x -C "$src"
fi
mkdir -p "$work/src"
rm -rf "$work/src/ocsuite" "$work/tests"
cp -pR "$src/src/ocsuite" "$work/src/ocsuite"
for part in problems solvers benchmarks; do  # -p keeps the mtimes mutmut compares
    cp -pR "$src/$part" "$work/src/ocsuite/$part"
done
cp -pR "$src/tests" "$work/tests"
cp -p "$repo/pyproject.toml" "$work/pyproject.toml"
find "$work/src" "$work/tests" -name __pycache__ -type d -prune -exec rm -rf {} +

globs=()
for m in "${modules[@]}"; do
    case $m in
        ocsuite.*) globs+=("$m") ;;  # a mutmut name or pattern, e.g. 'ocsuite.problems.friction.claims.*0'
        *) [ -f "$src/problems/$m/claims.py" ] || { echo "no problems/$m/claims.py" >&2; exit 2; }
           globs+=("ocsuite.problems.$m.claims.*") ;;
    esac
done

cd "$work"
"$venv/bin/mutmut" run --max-children "${MUTMUT_CHILDREN:-1}" "${globs[@]}"
"$venv/bin/mutmut" results  # the mutants not killed; mutmut show NAME (in mutants/) gives the diff
