# Paper Fig. 4 (a): another kind of object (a wrench) from a start in a corner, with a coarse
# discretisation of the configuration space (large lattice steps, few orientations).
scene:
  image: ../examples/data/fig4_object.png
  segmentation: {background: flatten, polarity: bright}
  target: {select: center}
gripper: {finger_length: 30, finger_thickness: 6, palm_thickness: 8, min_opening: 0, max_opening: 60}
start: [220, 30, 0.0, 60]
planner:
  name: potential_bfs
  time_limit: 5.0
  seed: 1
  params: {potential: paper, fine_step: 2.0, coarse_step: 8.0, theta_step: 0.0982, coarse_theta_step: 0.785, d_step: 4.0}
output: {json: ../out/paper_fig4_coarse.json, png: ../out/paper_fig4_coarse.png}
