site_name: dmsnn
site_description: Differential Mapping Spiking Neural Network for sensor-based robot control
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Getting started (your own arm): getting-started.md
  - Command line: cli.md
  - Python API: api.md
  - Results: results.md
  - Watching a run (Rerun): viewer.md
  - Worlds:
      - Kinematic: kinematic.md
      - Camera: camera.md
      - The UR3 through the camera: ur3.md
      - Cable: shape.md
  - The model:
      - Model: model.md
      - Input layouts: layouts.md
      - Engine: engine.md
      - Online adaptation: adaptation.md
      - Export to NIR: export.md
  - Sweeps: sweeps.md
  - Robots and hardware:
      - Robots: robots.md
      - Hardware: hardware.md
      - The servo loop on the robot's clock: rate.md
  - Settings: settings.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - toc:
      permalink: true
  - tables
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
