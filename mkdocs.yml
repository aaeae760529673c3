# `make docs` builds the site into site/ in strict mode (a warning fails the build);
# tests/docs/test_site.py builds it too.
site_name: latcoop
site_description: Latency-aware collaborative perception
docs_dir: docs
site_dir: site
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Using latcoop:
      - Python API: api.md
      - Experiments and benchmarks: experiments.md
      - Streaming: streaming.md
      - Time on the road: timing.md
      - Pictures: pictures.md
      - Scaling out: scaling.md
      - Datasets: datasets.md
      - Writing a plugin: plugins.md
  - Components:
      - Conventions and the layers: conventions.md
      - The synthetic world: world.md
      - Fusers: fusers.md
      - Compensators: compensators.md
      - Metrics: metrics.md
  - Results:
      - Index: results/index.md
      - Findings: results/findings.md
  - API reference: reference.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            heading_level: 3
validation:
  # Links from the docs to the repository beyond docs/ (the source, the examples, the research
  # area) are not pages of the site; tests/docs/test_links.py checks that every one of them exists.
  links:
    not_found: info
    unrecognized_links: info
  nav:
    omitted_files: info
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
