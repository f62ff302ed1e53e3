site_name: vibroseed
site_description: DEM simulation and design of vibrating air-suction seed-metering devices
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false          # no web fonts: the site builds and reads offline
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - User guide: guide.md
  - Scenario reference: scenario-reference.md
  - Physics notes: physics.md
  - The metering model: metering.md
  - The air at the hole (OpenFOAM): airflow.md
  - The LAMMPS bridge: lammps.md
  - Engine internals: internals.md
  - The GPU engine (Warp): gpu.md
  - Performance: performance.md
  - Decisions: decisions.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
