# The documentation site: the guides (docs/guide/), the tutorial notebook and the API
# reference of the Python package (docs/api/, rendered from the numpydoc docstrings by
# mkdocstrings). scripts/test.sh builds it with --strict: any warning fails the build.
site_name: rhi
site_description: The rubber-hand illusion on a simulated robot, and the statistics of human rubber-hand data.
docs_dir: docs
site_dir: target/site
theme:
  name: readthedocs
  navigation_depth: 3
exclude_docs: |
  tutorial/*.ipynb
nav:
  - Guides:
      - The rhi command: guide/commands.md
      - Read-outs and calibration: guide/readouts.md
      - Fusion or hypothesis selection?: guide/comparison.md
      - Fitted against fitted (rhi models): guide/models.md
      - Designing the next human study (rhi design): guide/design.md
      - Extensions of the model: guide/extensions.md
      - Seeing a trial (Foxglove, video): guide/foxglove.md
      - From Python: guide/python.md
      - Human data (for psychologists): guide/human-data.md
      - Guarantees, development, layout: guide/guarantees.md
  - API reference:
      - Overview: api/index.md
      - Loading a study: api/loading.md
      - Analysis: api/analysis.md
      - Statistical tests: api/tests.md
      - Fitting and predicting: api/fit.md
      - Figures: api/plot.md
      - Data without people: api/data.md
not_in_nav: |
  SPEC.md
  dask.md
validation:
  nav:
    omitted_files: info
  links:
    not_found: warn
    anchors: warn
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: false
            separate_signature: false
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - toc:
      permalink: true
