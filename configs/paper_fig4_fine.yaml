# Paper Fig. 4 (b): the same start with a fine discretisation of the configuration space
# (one-cell steps near the object: the fingers match the contour).
# First stable grasp over seeds 1-10: 0.35 to 1.3 s (the border field leads past the curved
# head, which the fingers can only pinch, to the parts a stable grasp touches).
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
  params: {potential: paper, fine_step: 1.0}
output: {json: ../out/paper_fig4_fine.json, png: ../out/paper_fig4_fine.png}
