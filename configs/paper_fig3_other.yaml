# Paper Fig. 3: a workspace with several pegs and holes; grasp the centre peg avoiding the others;
# another start.
scene:
  image: ../examples/data/fig3_pegs.png
  segmentation: {background: flatten, polarity: dark}
  target: {select: center}
  resolution_m: 0.001
gripper: {finger_length: 30, finger_thickness: 6, palm_thickness: 8, min_opening: 0, max_opening: 60}
start: [200, 40, 0.0, 60]
planner:
  name: potential_bfs
  time_limit: 5.0
  seed: 1
  params: {potential: paper}
output: {json: ../out/paper_fig3_other.json, png: ../out/paper_fig3_other.png}
