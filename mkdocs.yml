# dropkit documentation site: `make docs` (mkdocs build --strict: every warning is an error).
site_name: dropkit
site_description: Wheelset drop tests — ingest, DSP, insertion loss, wheel–track simulation, sign-off reports
docs_dir: docs
site_dir: build/site
strict: true
exclude_docs: |
  hooks.py
  hooks_viscoelastic.py
theme:
  name: readthedocs   # built into mkdocs: no theme package to keep up to date
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
hooks:
  - docs/hooks.py
  - docs/hooks_viscoelastic.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: warn
extra:
  # Pages written on other branches: listed in the nav when the file exists, skipped otherwise
  # (docs/hooks.py), so the strict build never depends on the order branches are merged in.
  optional_pages:
    - studies.md
    - benchmarks-simulate.md
nav:
  - Home: index.md
  - User guide:
      - Data formats and ingest: guide/formats.md
      - Analysis: guide/analysis.md
      - Simulation: guide/simulation.md
      - Report and templates: guide/report.md
      - Report data fields: guide/report-data.md
      - The store from SQL and pandas: open-store.md
      - The shared store (campaigns, catalog, S3): shared-store.md
      - SQL across campaigns (dropkit query): query.md
      - Calibration: calibrate.md
      - Model discrepancy (statistics): discrepancy.md
      - Studies: studies.md
  - Extending dropkit: extending.md
  - Model: model.md
  - Viscoelastic layers: viscoelastic.md
  - Verification: verification.md
  - Benchmarks:
      - Overview: benchmarks.md
      - Simulator speed: benchmarks-simulate.md
  - Why dropkit differs from Hou et al.: decisions.md
  # "API reference" is appended by docs/hooks.py: one page per package, from the docstrings.
