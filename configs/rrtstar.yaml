# The classical two-phase baseline on the Fig. 3 "far away" problem: enumerate stable grasps,
# plan the approach to their pre-grasps with OMPL's RRT*, then close the fingers.
scene:
  image: ../examples/data/fig3_pegs.png
  segmentation: {background: flatten, polarity: dark}
  target: {select: center}
gripper: {finger_length: 30, finger_thickness: 6, palm_thickness: 8, min_opening: 0, max_opening: 60}
start: [45, 45, 0.0, 60]
planner:
  name: rrtstar
  time_limit: 10.0
  seed: 1
  params: {range: 20.0}
output: {json: ../out/rrtstar.json, png: ../out/rrtstar.png}
