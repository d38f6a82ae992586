# The documentation site: `mkdocs build --strict` (test/test_docs.py runs it) fails on a
# broken link, a missing anchor or a page left out of the nav.
site_name: oeg_ros
site_description: Online explanation generation for ROS 2
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false  # the system's fonts: the site loads nothing from the internet
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - The command line: cli.md
  - The ROS interface: ros.md
  - Running beside PlanSys2: plansys2.md
  - What the executor does, in words: events.md
  - A bound on every wait: deadlines.md
  - Semantics: semantics.md
  - Narration on any domain: lexicon.md
  - Asking the robot: questions.md
  - The human study: study.md
  - Benchmarks and the paper: benchmarks.md
  - Security: security.md
  - Development: development.md

# Data, not pages: the benchmark outputs (docs/bench/*.txt, *.json) are copied as
# files and linked as such; the committed report runs (docs/results/) and the
# folder's README are pages the others link to, outside the nav.
not_in_nav: |
  /bench/README.md
  /bench/tuning.md
  /results/
  /study-simulated/

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
