site_name: ocsuite
site_description: A benchmark suite for optimal-control problems taken from robotics papers
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # the installed package's layout (problems/ is ocsuite.problems, ...), laid out
          # as links by docs/hooks.py: the checkout's package-dir mapping is not a folder tree
          paths: [build/api-src]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Running: running.md
  - Reading the report: report.md
  - Backends and settings: backends.md
  - The papers:
      - Zhou, Jun and Krovi (cable robot): papers/zhou-cable-robot.md
      - Goswami and Peshkin (hydraulic wrist): papers/goswami-accommodation.md
      - van Duin et al. (impulse control): papers/van-duin-friction.md
  - Adding a problem or a backend: extending.md
  - Benchmarks of the harness: benchmarks.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - File formats: reference/formats.md
      - Results columns: reference/columns.md
  - Architecture: architecture.md
  - Contributing:
      - Contributing: contributing.md
      - Dependencies: dependencies.md
      - Mutation testing: mutation.md
  - Changelog: changelog.md
