# Benchmark suite: `omplgrasp benchmark configs/bench_suite.yaml [--runs N] [--jobs N]`.
# The paper's figures, seeded random clutter of increasing density, and the real
# `coins` image of scikit-image (left out when scikit-image is not installed).
benchmark:
  planners: [potential_bfs, rrtstar, rrtconnect, kpiece1, bitstar]
  runs: 10
  time_limit: 5.0
  seed: 1
  experiments: [end_to_end, approach]
  scenes:
    - {name: fig2, config: paper_fig2.yaml}
    - {name: fig3_over, config: paper_fig3_over.yaml}
    - {name: fig3_far, config: paper_fig3_far.yaml}
    - {name: fig3_other, config: paper_fig3_other.yaml}
    - {name: fig4, config: paper_fig4_fine.yaml}
    - {name: clutter_10, clutter: {seed: 1, obstacles: 10}}
    - {name: clutter_20, clutter: {seed: 2, obstacles: 20}}
    - {name: clutter_40, clutter: {seed: 3, obstacles: 40}}
    - {name: clutter_60, clutter: {seed: 4, obstacles: 60}}
    - {name: coins, coins: {}}
