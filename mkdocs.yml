# The docs site: the guides in docs/ plus an API reference rendered from the docstrings.
#   pip install -e ".[docs]" && mkdocs build --strict   (or: mkdocs serve)
site_name: tentarl
site_description: TorchRL robot navigation from occupancy values of motion primitives (Tentabot DRL)
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # the docstrings document related arguments together ("range_min, range_max:") and
            # read their types from the signature
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

validation:
  omitted_files: warn
  absolute_links: info
  unrecognized_links: warn
  anchors: info

nav:
  - Home: index.md
  - Installation: installation.md
  - Guides:
      - Method: method.md
      - Environment: environment.md
      - Maps: maps.md
      - Generated worlds: worlds.md
      - Transforms: transforms.md
      - Training recipes: recipes.md
      - Evaluation: evaluation.md
      - Replay of robot data: replay.md
      - Stable-baselines3: sb3.md
      - Results at a glance: results-summary.md
      - Results: results.md
      - Benchmarks: benchmarks.md
      - "Tests: what the suite proves": testing.md
      - "Scale: GPU, Ray, CPU path": scale.md
  - API reference:
      - api/index.md
      - Functional core: api/core.md
      - Environments: api/envs.md
      - Sensors: api/sensors.md
      - Simulation assets: api/sim.md
      - Transforms: api/transforms.md
      - Models: api/models.md
      - Training: api/training.md
      - Planners: api/planners.md
      - Evaluation: api/evaluation.md
      - Replay: api/replay.md
      - Configs, export, CLIs: api/tools.md
