# Paper Fig. 2: a non-convex planar object alone; stable grasps near the centre of mass.
# The best grasp has one finger across the two lips of a notch and the other on a ridge
# vertex: no parallel-face or point-contact search finds it.
scene:
  image: ../examples/data/fig2_object.png
  segmentation: {background: flatten, polarity: dark}
  target: {select: center}
  resolution_m: 0.001
  focus: centroid
gripper: {finger_length: 30, finger_thickness: 6, palm_thickness: 8, min_opening: 0, max_opening: 60}
fields: {connectivity: 4, alpha: 1.0, beta: 1.0}
start: [190, 60, 1.571, 60]
planner:
  name: potential_bfs
  time_limit: 5.0
  seed: 1
  params: {potential: paper, max_grasps: 6}
output: {json: ../out/paper_fig2.json, png: ../out/paper_fig2.png}
