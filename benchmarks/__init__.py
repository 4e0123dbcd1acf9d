"""The harness: command line, suites, runner, store, report, comparison and benchmark scripts."""

if __name__ != "ocsuite.benchmarks":  # the folder is a part of ocsuite, not a package of its own
    raise ImportError(f"{__name__}: import ocsuite.benchmarks instead (install the ocsuite distribution)")
