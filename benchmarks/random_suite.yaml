# New random clutter scenes (seeds not in configs/bench_suite.yaml), for the first-grasp
# tail against the strongest two-phase pipeline: omplgrasp benchmark benchmarks/random_suite.yaml --jobs 2
benchmark:
  planners: [potential_bfs, antipodal_rrtconnect]
  runs: 3
  time_limit: 3.0
  seed: 1
  experiments: [end_to_end]
  scenes:
    - {name: r11_15, clutter: {seed: 11, obstacles: 15}}
    - {name: r12_25, clutter: {seed: 12, obstacles: 25}}
    - {name: r13_35, clutter: {seed: 13, obstacles: 35}}
    - {name: r14_45, clutter: {seed: 14, obstacles: 45}}
    - {name: r15_20, clutter: {seed: 15, obstacles: 20}}
    - {name: r16_30, clutter: {seed: 16, obstacles: 30}}
    - {name: r17_50, clutter: {seed: 17, obstacles: 50}}
    - {name: r18_10, clutter: {seed: 18, obstacles: 10}}
