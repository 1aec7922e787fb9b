site_name: offboard-fxt
site_description: Offboard quadrotor flight controller (fixed-time sliding mode with a disturbance observer) for PX4 and ArduPilot over MAVLink, with a bundled SITL-like plant.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Flying your own vehicle: own-vehicle.md
  - Missions: missions.md
  - Live view and MCAP logs: live-view.md
  - Embedding: embedding.md
  - Reproducing the paper: paper.md
  - Campaigns on Dask: campaigns.md
  - The paper's claims on realistic vehicles: study.md
  - Results: results.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - Control law: control-law.md
  - The bundled plant: plant.md
  - Real autopilot logs: real-sitl/README.md
  - Reference:
      - Commands: commands.md
      - CLI reference: cli.md
      - API reference: api.md

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

hooks:
  - scripts/docs_hooks.py

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
