site_name: ptctrl
site_description: Symbolic acausal powertrain plants, linearization and MPC for powertrain control engineers
repo_name: ptctrl
docs_dir: docs
strict: true
exclude_docs: |
  /_hooks/

theme:
  name: material
  font: false          # no web fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: blue grey
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      primary: blue grey
      toggle:
        icon: material/brightness-4
        name: light mode

hooks:
  - docs/_hooks/studies.py

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            docstring_section_style: table
            extensions:
              - docs/_hooks/sphinx_roles.py
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_submodules: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            heading_level: 2
            filters: ["!^_"]

nav:
  - Home: index.md
  - Installation: installation.md
  - Quick start: quickstart.md
  - Concepts:
      - Architecture: concepts/architecture.md
      - Flanges and sign conventions: concepts/flanges-and-signs.md
      - Rigid couplings and state selection: concepts/rigid-couplings-and-state-selection.md
      - Modes and events: concepts/modes-and-events.md
      - Operating points and linearization: concepts/operating-points-and-linearization.md
      - Parameters: concepts/parameters.md
      - Fair closed-loop comparisons: concepts/fair-comparison.md
      - Sensors and estimation: concepts/sensors-and-estimation.md
  - How-to guides:
      - Add a component: how-to/add-a-component.md
      - Write an MPC problem: how-to/write-an-mpc-problem.md
      - Run a sweep: how-to/run-a-sweep.md
      - Export an FMU: how-to/export-an-fmu.md
      - Export an MPC as C: how-to/export-an-mpc.md
  - Studies: studies.md
  - API reference:
      - api/index.md
      - Plant core: api/plant.md
      - Component library: api/library.md
      - Torque converter: api/converter.md
      - Driveline: api/driveline.md
      - Engine: api/engine.md
      - Simulation: api/sim.md
      - Trim and linearization: api/linearize.md
      - Analyses: api/analysis.md
      - Controllers: api/controllers.md
      - MPC: api/mpc.md
      - Closed-loop evaluation: api/evaluation.md
      - Powertrain: api/powertrain.md
      - Drive cycles: api/cycles.md
      - Studies: api/study.md
      - Sweeps: api/sweep.md
      - FMU export: api/export.md
      - Examples: api/examples.md
      - Reports: api/reports.md
      - Base modules: api/errors.md
