site_name: neurorat
site_description: Rate-coded and spiking brain circuits in JAX, embodied in a simulated rat in the plus maze, and lesioned to see what breaks.
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false

theme:
  name: material
  font: false          # no Google Fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

nav:
  - Home: index.md
  - Architecture: architecture.md
  - Getting started: getting-started.md
  - Tutorial: tutorial.md
  - The rat's brain: brain.md
  - Basal ganglia: basal_ganglia.md
  - Spiking basal ganglia: spiking.md
  - Environment: environment.md
  - Lesions: lesions.md
  - Scaling out: scaling.md
  - Command line: cli.md
  - Analysis: analysis.md
  - Recordings: recordings.md
  - Replication: replication.md
  - Fitting: fit.md
  - Benchmarks: benchmarks.md
  - API reference:
      - Populations: reference/populations.md
      - Circuits: reference/circuits.md
      - Lesions: reference/lesion.md
      - Models: reference/models.md
      - Environments: reference/environments.md
      - Runtime: reference/runtime.md
      - Experiments and studies: reference/experiments.md
      - Recordings: reference/recordings.md
      - Analysis: reference/analysis.md
      - Plots: reference/plots.md
