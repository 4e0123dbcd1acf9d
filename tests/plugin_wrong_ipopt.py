"""casadi-ipopt whose answers are nudged off the solution: a test-only wrong backend."""

from ocsuite.solvers.casadi_nlp import CasadiNLPBackend


class _Nudged:
    def __init__(self, inner):
        self.inner = inner

    def solve(self, data):
        result = self.inner.solve(data)
        if result.x is not None:
            result.x = result.x + 0.5
        return result


class WrongIpopt(CasadiNLPBackend):
    def __init__(self):
        super().__init__("ipopt")

    def build(self, formulation, settings, time_limit_s=None):
        return _Nudged(super().build(formulation, settings, time_limit_s))


BACKENDS = [WrongIpopt()]
