# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (live) or
# `mkdocs build --strict` (what CI runs; the tutorials are executed during the build).
site_name: fodesign
site_description: Fault-tolerant containment control of fractional-order multi-agent systems
repo_name: fodesign
strict: true
docs_dir: docs
site_dir: out/site   # /out/ is git-ignored

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default

# docs/hooks/ holds the build's own code, not pages.
exclude_docs: |
  hooks/

hooks:
  - docs/hooks/cli_reference.py

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - mkdocs-jupyter:
      # The tutorials are jupytext percent scripts; each is executed while the site is built,
      # and a cell that raises fails the build (allow_errors: false).
      include: ["tutorials/*.py"]
      execute: true
      allow_errors: false
      include_source: true
      # Always execute: the cache key is the notebook text alone, so a cached page would hide
      # a change of the code that breaks it.
      cache: false
      ignore_h1_titles: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Python API guide: tutorials/python_api.py
  - Tutorials:
      - 1. The paper's example and its escape: tutorials/t1_paper.py
      - 2. Your own scenario: tutorials/t2_own_scenario.py
      - 3. A robustness campaign: tutorials/t3_campaign.py
      - 4. Tuning and a fair comparison: tutorials/t4_tune_compare.py
      - 5. The C controller: tutorials/t5_codegen.py
  - Reference:
      - Command line: reference/cli.md
      - Scenario format: scenario-format.md
      - Campaign format: reference/campaign-format.md
      - Architecture: architecture.md
      - API:
          - fodesign: reference/api/fodesign.md
          - fodesign.scenario: reference/api/scenario.md
          - fodesign.check: reference/api/check.md
          - fodesign.simulation: reference/api/simulation.md
          - fodesign.metrics: reference/api/metrics.md
          - fodesign.sweep: reference/api/sweep.md
          - fodesign.tune: reference/api/tune.md
          - fodesign.compare: reference/api/compare.md
          - fodesign.report: reference/api/report.md
          - fodesign.fde: reference/api/fde.md
          - lmi: reference/api/lmi.md
          - codegen: reference/api/codegen.md
