# Yaw off the arm's plane: a 5-DOF arm cannot point sideways; the nearest reachable one is offered.
MOVES 400, 0, 300, 0, 0, 30
MOVES 400, 100, 300, 0, 0, 14
