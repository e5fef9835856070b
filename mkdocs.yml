site_name: uavswarm
site_description: PyTorch-native anti-jamming UAV swarms with null-steering antennas
repo_url: https://github.com/uavswarm/uavswarm
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Results: results.md
  - Guide:
      - The model: model.md
      - Configuration and sweeps: configuration.md
      - Planners: planners.md
      - Worlds: worlds.md
      - Data sets and learners: learning.md
      - Environment and RL: rl.md
      - Agents and safety: agents.md
      - Performance: performance.md
  - Developers:
      - Architecture: architecture.md
      - Extending: extending.md
      - Mutation testing: mutation.md
      - Measurement notes: notes.md
  - API reference:
      - physics: reference/physics.md
      - problems: reference/problems.md
      - planners: reference/planners.md
      - learning: reference/learning.md
      - workflows: reference/workflows.md
