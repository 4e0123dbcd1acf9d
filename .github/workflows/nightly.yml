# Every night: the nightly suite against the committed baseline (results/baseline), then
# one static site (the documentation, the night's dashboard, earlier nights' pages, the
# history: .ci/site), uploaded as an artifact and published to the repository's GitHub
# Pages. The steps are in .ci/nightly and .ci/site, so the same job runs on a workstation.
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
      # each night's dashboard, kept between nights for the published site
      - uses: actions/cache/restore@v4
        with:
          path: results/runs/pages
          key: ocsuite-pages-${{ github.run_id }}
          restore-keys: ocsuite-pages-
      - name: nightly suite, comparison and report
        env:
          OCSUITE_OUT: results/runs/nightly
        run: bash .ci/nightly nightly
      - name: the site (documentation, the night's dashboard, earlier nights, the history)
        if: always()
        run: |
          .venv/bin/pip install --quiet -c constraints.txt '.[docs]'
          bash .ci/site results/runs/nightly site
      - uses: actions/cache/save@v4
        if: always()
        with:
          path: results/runs/pages
          key: ocsuite-pages-${{ github.run_id }}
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
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: nightly-site
          path: site
      # published as the repository's GitHub Pages site (Settings > Pages > Source: GitHub Actions)
      - uses: actions/upload-pages-artifact@v3
        if: always()
        with:
          path: site

  publish:
    needs: nightly
    if: always() && needs.nightly.result != 'cancelled'
    runs-on: ubuntu-latest
    permissions:
      pages: write
      id-token: write
    environment:
      name: github-pages
      url: ${{ steps.deploy.outputs.page_url }}
    steps:
      - id: deploy
        uses: actions/deploy-pages@v4
