# The documentation site: `make docs` builds it into site/ (mkdocs build --strict: a broken
# link, a missing picture or an unresolved API reference fails the build).
site_name: rocketfmu
site_description: A multistage point-mass rocket flight model, its FMI 2.0 co-simulation FMUs and flight-log telemetry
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
  - Getting started: index.md
  - Your rocket:
      - Rocket files, motors, drag: rocket.md
      - The rocket file, field by field: rocket-format.md
      - Motors by name, ThrustCurve.org: motors.md
      - Drag, stability and OpenRocket import: aerodynamics.md
  - Flying:
      - simulate: flying.md
      - Launch-day weather: weather.md
      - Recovery: recovery.md
      - Air brakes: airbrakes.md
  - FMUs: fmus.md
  - Flight logs:
      - Logs, MCAP and viewers: logs.md
      - How the readers work: flight-logs.md
  - Comparing and calibrating: compare.md
  - Studies: studies.md
  - The model: model.md
  - Speed: speed.md
  - Examples: examples.md
  - API:
      - rocketfmu: api/index.md
      - rocketfmu.rocket: api/rocket.md
      - rocketfmu.flight: api/flight.md
      - rocketfmu.core.stepper: api/stepper.md
      - rocketfmu.telemetry: api/telemetry.md
      - rocketfmu.analysis: api/analysis.md
      - rocketfmu.fmu.master: api/fmu-master.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # Paths are from the repository root (examples/...); a missing file fails the build.
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
