site_name: ev-srm-env
site_description: A Gymnasium environment of an electric vehicle driven by a switched reluctance motor
repo_url: https://github.com/ev-srm-env/ev-srm-env
docs_dir: docs
exclude_docs: |
  hooks.py
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - The environment: env.md
  - The benchmark: benchmark.md
  - Training agents: training.md
  - Scale-out on Ray: cluster.md
  - The paper reproduced: paper.md
  - The model: model.md
  - Performance: performance.md
  - Tests: tests.md
  - History of the agents: history.md
  - API reference: api.md
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
