# The documentation site: `make docs` builds it into site/ (mkdocs build --strict);
# `make test` builds it strictly too, so a broken link or reference fails.
site_name: mba — the Modular Behavioral Agent
site_description: >-
  The ARM decoder of Hwang, Lo and Liu (IEEE TIM 2009) as RTL with a bit- and
  cycle-exact golden model, its firmware, a robot world and co-simulation.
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
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            # Docstring nits (an untyped or unlisted parameter) are not broken links:
            # they do not fail the strict build.
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_source: false
            show_if_no_docstring: false
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: false

nav:
  - Home: index.md
  - The paper: paper.md
  - Design:
      - The ARM decoder: arm-decoder.md
      - FPGA targets: fpga.md
      - Firmware: firmware.md
      - Agents by declaration: agents.md
      - The robot world: world.md
      - Layout: layout.md
  - Using it:
      - Input files: inputs.md
      - Schemas: schemas.md
      - Sweeps: sweeps.md
      - Hardware in the loop: serial.md
  - Evidence:
      - Verification: verification.md
      - Results: results.md
      - Soak: soak.md
  - API reference:
      - api/index.md
      - The contract: api/contract.md
      - The RTL: api/rtl.md
      - The FPGA flow: api/flow.md
      - Formal harnesses: api/formal.md
      - The firmware: api/firmware.md
      - The world: api/world.md
      - Co-simulation: api/cosim.md
      - The closed loop and the CLI: api/loop.md
      - Evaluation and sweeps: api/evaluate.md
  - Changelog: changelog.md
