site_name: PhysField
site_description: Multi-agent area coverage with dynamic global potential fields.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - The model and our choices: model.md
  - Configuration: configuration.md
  - Command line: cli.md
  - The paper's experiments, and yours: experiments.md
  - Benchmark: benchmark.md
  - Evolution that wins: evolution.md
  - Baselines: baselines.md
  - Beyond the paper: beyond.md
  - Maps: maps.md
  - Real areas: areas.md
  - Swarm scale: scale.md
  - Decentralized coverage: comms.md
  - Targets and traffic: targets.md
  - UAVs as they fly: uavs.md
  - Robots in the loop: robots.md
  - Clusters: clusters.md
  - RL environments: rl.md
  - Reliability: reliability.md
  - Performance: performance.md
  - Python API: api.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            # Our docstrings are prose with ``code``: no section style to parse.
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
