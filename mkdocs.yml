site_name: mfpipe
site_description: Declarative progressive multi-frame rendering of information-cartography scenes.
docs_dir: docs
strict: true
exclude_docs: |
  /gen_reference.py
  /*.txt
  /*.json
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_reference.py
  - mkdocstrings:
      handlers:
        python:
          paths: [., schemas, kernels]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            docstring_style: google
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - How-to:
      - The command line and Python: how-to/command-line.md
      - Pipeline files: how-to/pipeline-files.md
      - Treemaps: how-to/treemaps.md
      - Voronoi maps: how-to/voronoi.md
      - Meshes: how-to/meshes.md
      - Legends and colours: how-to/legends.md
      - Posters: how-to/posters.md
      - Projections: how-to/projections.md
      - The viewer: how-to/viewer.md
      - In a notebook: how-to/notebook.md
      - The accuracy study: how-to/accuracy.md
      - Accuracy tables: accuracy.md
      - Benchmarks: how-to/benchmarks.md
      - Clusters: how-to/clusters.md
  - Reference:
      - Pipeline format: reference/pipeline.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
  - Explanation:
      - How it works: explanation/how-it-works.md
      - Multi-frame sampling: explanation/multi-frame.md
      - The effects: explanation/effects.md
      - Agreement between backends: explanation/agreement.md
      - Numerics and hard cases: explanation/numerics.md
      - Performance: explanation/performance.md
  - Contributing: contributing.md
