# Table of contents: a chapter is one MyST notebook in chapters/, its exercise the release
# notebook (exercises/ is a link to the repository's exercises/ folder).
format: jb-book
root: intro
parts:
  - caption: Foundations
    numbered: true
    chapters:
      - file: chapters/01-what-is-rl
      - file: chapters/02-mdp
  - caption: Exercises
    chapters:
      - file: exercises/ex01-mdp/ex01-mdp
  - caption: Reference
    chapters:
      - file: notation
      - file: references
