# The three movements of the paper, in its own notation.
# MOVEJ j1, j2, j3, j4, j5: joint angles in degrees.
# MOVES x, y, z, roll, pitch, yaw: straight line, mm and degrees (pitch 90 = pointing down).
# MOVEC target VIA via: circular arc through `via` to `target`.

SPEED 50
MOVEJ 0, 90, -90, -90, 0
SPEED 12                       # Cartesian moves: 12 % of 600 mm/s, what the joints allow here
MOVES 350, 0, 200, 0, 90, 0
MOVES 400, 0, 150, 0, 90, 0
MOVEC 300, 0, 150, 0, 90, 0 VIA 350, 0, 200, 0, 90, 0
HOME
