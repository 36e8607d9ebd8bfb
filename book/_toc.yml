# Chapters list the executed notebooks by their name under executed/ (the harness stages them).
format: jb-book
root: intro
parts:
  - caption: Getting started
    chapters:
      - file: chapters/00_tour
        sections:
          - file: executed/00_tour
  - caption: Results
    chapters:
      - file: report
