# The documentation site: `make docs` writes the reference pages from the code
# (docs/generate.py) and builds the site into build/site with `mkdocs build --strict`.
site_name: PhotoAgent
site_description: A robotic photographer with a 3D Gaussian Splatting world model.
docs_dir: pages
site_dir: ../build/site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
validation:
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Using it: usage.md
  - Stages:
      - Capture: capture.md
      - World model: world-model.md
      - Perception: perception.md
      - Reasoning: reasoning.md
      - Reflection: reflection.md
      - Execution, robots and safety: execution.md
  - Real captures: real-captures.md
  - Benchmarks: benchmarks.md
  - Speed and memory: speed.md
  - The run directory: run-directory.md
  - Design: design.md
  - History: history.md
  - Reference:
      - Command line: reference/cli.md
      - Configuration: reference/config.md
      - Artifacts: reference/artifacts.md
      - Perception model card: reference/model-card.md
