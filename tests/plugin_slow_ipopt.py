"""casadi-ipopt, 50 ms slower per solve: a test-only delay for the comparison tests."""

import time

from ocsuite.solvers.casadi_nlp import CasadiNLPBackend


class _Delayed:
    def __init__(self, inner):
        self.inner = inner

    def solve(self, data):
        time.sleep(0.05)
        return self.inner.solve(data)


class SlowIpopt(CasadiNLPBackend):
    def __init__(self):
        super().__init__("ipopt")

    def build(self, formulation, settings, time_limit_s=None):
        return _Delayed(super().build(formulation, settings, time_limit_s))


BACKENDS = [SlowIpopt()]
