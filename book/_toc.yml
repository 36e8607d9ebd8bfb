# Chapters list the executed notebooks by their name under executed/ (the harness stages them).
format: jb-book
root: intro
parts:
  - caption: Teaching with this book
    chapters:
      - file: course
  - caption: Getting started
    chapters:
      - file: chapters/00_tour
        sections:
          - file: executed/00_tour
          - file: executed/00s_statistics
  - caption: Foundations
    chapters:
      - file: chapters/01_mp
        sections:
          - file: executed/01_movement_primitives
      - file: chapters/02_cnp
        sections:
          - file: executed/02_cnp_from_scratch
  - caption: Social navigation
    chapters:
      - file: chapters/03_nav
        sections:
          - file: executed/03a_nav_world
          - file: executed/03b_global_controller
          - file: executed/03c_local_controller
          - file: executed/03d_failure_prediction
          - file: executed/03e_pipeline
          - file: executed/03f_static_geometry
  - caption: Several modes
    chapters:
      - file: chapters/04_cnep
        sections:
          - file: executed/04a_cnep_from_scratch
          - file: executed/04b_cnep_benchmarks
          - file: executed/04c_baxter_obstacle
          - file: executed/04d_baxter_pick_place
  - caption: Periodic skills
    chapters:
      - file: chapters/05_pemp
        sections:
          - file: executed/05a_pemp_from_scratch
          - file: executed/05b_adroit_hammer
          - file: executed/05c_ur10_bottle
          - file: executed/05d_ur10_real
  - caption: Beyond the thesis
    chapters:
      - file: chapters/06_beyond
        sections:
          - file: executed/06a_pe_cnep
          - file: executed/06b_global_cnep
          - file: executed/06c_local_velocity
          - file: executed/06d_expert_count
          - file: executed/06e_coefficient_search
  - caption: Results
    chapters:
      - file: report
  - caption: API reference
    chapters:
      - file: api/index
        sections:
          - file: api/models
          - file: api/training
          - file: api/data
          - file: api/evaluation
          - file: api/baselines
          - file: api/control
          - file: api/sim
          - file: api/nav
          - file: api/plumbing
