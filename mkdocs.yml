site_name: rlpf
site_description: Global direct policy search by particle filtering (RLPF), a fast ask/tell optimiser with a Rust core
repo_url: https://github.com/rlpf/rlpf
edit_uri: ""
strict: true

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections

nav:
  - Home: index.md
  - Guide: guide.md
  - Reliability and performance: reliability.md
  - Benchmark figures: benchmarks.md
  - API reference:
      - rlpf: api/rlpf.md
      - rlpf.online: api/online.md
      - rlpf.rl: api/rl.md
      - rlpf.ray: api/ray.md
      - rlpf.problems: api/problems.md
      - rlpf.baselines: api/baselines.md
  - Changelog: CHANGELOG.md

hooks:
  - docs/hooks.py

exclude_docs: |
  *.py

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
          paths: [python]
          options:
            docstring_style: numpy
            allow_inspection: false   # the compiled module is read from its stub (docstrings: the extension)
            extensions:
              - docs/griffe_rlpf.py:RlpfDocstrings
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_(?!_new__)"]    # the compiled class is made by __new__
            separate_signature: true
            show_signature_annotations: true
            merge_init_into_class: true
            heading_level: 2
