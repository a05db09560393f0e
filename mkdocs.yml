site_name: bldcsim
site_description: A simulator of position-sensorless brushless DC motor drives
site_dir: site
docs_dir: docs
strict: true
exclude_docs: |
  generated/gallery/mg_execution_times.md

theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

hooks:
  - docs/hooks.py

plugins:
  - search
  - gallery:
      conf_script: docs/gallery_conf.py
      examples_dirs: docs/gallery
      gallery_dirs: docs/generated/gallery
      filename_pattern: ".*"
      abort_on_example_error: true
      download_all_examples: false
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
            heading_level: 3
            members_order: source
            show_signature_annotations: true
            separate_signature: true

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
  - Getting started:
      - Installation: getting-started/install.md
      - The paper run: getting-started/paper-run.md
      - Your own motor: getting-started/own-motor.md
      - A first Python script: getting-started/first-script.md
  - User guide:
      - Scenarios and settings: guide/scenarios.md
      - The run folder: guide/run-folder.md
      - Verdicts and protections: guide/verdicts.md
      - Faults: guide/faults.md
      - Six-step and ESC drives: guide/six-step-esc.md
      - Sensorless methods and compare: guide/sensorless.md
      - Robustness: guide/robustness.md
      - Tuning and sweeps: guide/tuning.md
      - Replay against a bench capture: guide/replay.md
      - The Gymnasium environment: guide/gymnasium.md
      - Your own control code in C: guide/c-controller.md
      - FMU export: guide/fmu.md
      - Your own controller in Python: guide/python-controller.md
      - Long runs: guide/long-runs.md
      - The motor library: guide/motor-library.md
  - Theory:
      - theory/index.md
      - The model: theory/model.md
      - The paper's drive: theory/paper-drive.md
      - Sensorless methods: theory/sensorless-methods.md
      - From a datasheet to the model: theory/datasheet.md
      - The six-step ESC: theory/six-step-esc.md
      - The comparator front end: theory/comparator.md
      - The drive's protections: theory/protections.md
      - How the simulator is built: theory/structure.md
  - Reference:
      - Settings: reference/settings.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - Package layout: reference/layout.md
  - Validation: validation.md
  - Performance: performance.md
  - Known limitations: limitations.md
  - Gallery: generated/gallery
  - Adding a part: adding-a-part.md
  - Changelog: changelog.md
