# A 100 mm square in a horizontal plane, traced with straight-line moves (MOVES).
# The corners use the five-value ACL form x, y, z, pitch, roll: pitch -90 points the gripper
# down at every corner. (The six-value form would need yaw = atan2(y, x) at each corner,
# because a 5-DOF arm cannot turn the tool about the vertical independently of its base.)

POS c1 = XYZPR(300, -50, 150, -90, 0)
POS c2 = XYZPR(400, -50, 150, -90, 0)
POS c3 = XYZPR(400, 50, 150, -90, 0)
POS c4 = XYZPR(300, 50, 150, -90, 0)

SPEED 40
MOVEJ OFFS(c1, 0, 0, 50)
MOVES c1 SPEED 100 mm/s
MOVES c2 SPEED 60 mm/s
MOVES c3 SPEED 60 mm/s
MOVES c4 SPEED 60 mm/s
MOVES c1 SPEED 60 mm/s
MOVES OFFS(c1, 0, 0, 50) SPEED 100 mm/s
