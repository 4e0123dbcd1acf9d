# Every night: the nightly suite against the committed baseline (results/baseline).
# The steps are in .ci/nightly, so the same job runs on a workstation.
name: nightly

on:
  schedule:
    - cron: "17 2 * * *"
  workflow_dispatch:

jobs:
  nightly:
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      # the history table of earlier nights: restored, appended to by the run, saved again
      - uses: actions/cache/restore@v4
        with:
          path: results/runs/history.csv
          key: ocsuite-history-${{ github.run_id }}
          restore-keys: ocsuite-history-
      # the report's figures and model facts of earlier nights (ocsuite.cache): unchanged ones are not redrawn
      - uses: actions/cache/restore@v4
        with:
          path: ~/.cache/ocsuite
          key: ocsuite-report-cache-${{ github.run_id }}
          restore-keys: ocsuite-report-cache-
      - name: nightly suite, comparison and report
        env:
          OCSUITE_OUT: results/runs/nightly
        run: bash .ci/nightly nightly
      - uses: actions/cache/save@v4
        if: always()
        with:
          path: results/runs/history.csv
          key: ocsuite-history-${{ github.run_id }}
      - uses: actions/cache/save@v4
        if: always()
        with:
          path: ~/.cache/ocsuite
          key: ocsuite-report-cache-${{ github.run_id }}
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: nightly-run
          path: results/runs/nightly
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: nightly-report
          path: results/runs/nightly/report.html
