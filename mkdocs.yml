# The docs site: `make docs` builds it into artreg-out/site (mkdocs-material, mkdocstrings;
# the dev extra). `make test` builds it with --strict, and tests/test_docs.py runs every
# tutorial's code.
site_name: artreg
site_description: >-
  Visuo-tactile pose tracking and manipulation of unseen (articulated) objects: a manifold
  UKF on SE(3) with a Rust core.
repo_url: https://github.com/artreg/artreg
repo_name: artreg/artreg
docs_dir: docs
site_dir: artreg-out/site
strict: true
# Developer notes (docs/notes/) are built but kept out of the navigation.
not_in_nav: |
  /notes/
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Conventions: conventions.md
  - Tutorials:
      - Track a cloud: tutorials/track-a-cloud.md
      - Register a model: tutorials/register-a-model.md
      - Segment a frame: tutorials/segment-a-frame.md
      - Explore with your own robot: tutorials/your-own-robot.md
      - Replay a bag: tutorials/replay-a-bag.md
      - Evaluate with evo: tutorials/evaluate-with-evo.md
  - Recording format: recording-format.md
  - Sweeps on a cluster: sweeps.md
  - API reference:
      - The pipeline: reference/pipeline.md
      - Tracking and registration: reference/tracking.md
      - SE(3): reference/se3.md
      - Perception: reference/perception.md
      - Robots: reference/robots.md
      - Tracking recorded data: reference/track.md
      - Recordings: reference/recording.md
      - ROS: reference/ros.md
      - Interaction: reference/interaction.md
      - Control: reference/control.md
      - Simulation: reference/sim.md
      - Simulated trials: reference/trials.md
      - Sweeps: reference/sweep.md
      - Benchmarks: reference/bench.md
  - Architecture: architecture.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            extensions:
              - docs/griffe_rst.py:RstRoles
            docstring_style: numpy
            members_order: source
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
