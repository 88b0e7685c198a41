# Two reachable orientations whose SLERP leaves what a 5-DOF arm can do between them:
# the orientation is projected onto the reachable set along the way, and the check says how far.
MOVEJ XYZRPY(350, 0, 250, 0, 0, 0)
MOVES 250, 250, 200, 0, 80, 45 SPEED 100 mm/s
