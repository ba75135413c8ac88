# Paper Fig. 4 (b): the same start with a fine discretisation of the configuration space
# (one-cell steps near the object: the fingers match the contour).
# One-cell steps make the search much slower than the coarse one: 0.1 to 16 s to the first
# stable grasp over seeds 1-10 (corners pinched by the fingertips do not count as grasps).
scene:
  image: ../examples/data/fig4_object.png
  segmentation: {background: flatten, polarity: bright}
  target: {select: center}
gripper: {finger_length: 30, finger_thickness: 6, palm_thickness: 8, min_opening: 0, max_opening: 60}
start: [220, 30, 0.0, 60]
planner:
  name: potential_bfs
  time_limit: 20.0
  seed: 1
  params: {fine_step: 1.0}
output: {json: ../out/paper_fig4_fine.json, png: ../out/paper_fig4_fine.png}
