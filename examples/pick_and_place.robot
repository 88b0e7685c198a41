# Pick a part at one station and place it at another, approaching both from above.
# Cartesian positions use the ACL five-value form: x, y, z (mm), pitch, roll (deg);
# pitch -90 points the gripper straight down.

POS pick  = XYZPR(350, -100, 120, -90, 0)
POS place = XYZPR(350, 100, 120, -90, 0)

SPEED 50
HOME
OPEN

MOVEJ OFFS(pick, 0, 0, 100)          # joint move to 100 mm above the part
MOVES pick SPEED 20%                  # straight down, slower (20 % of 600 mm/s)
CLOSE
DELAY 0.5 s                           # let the fingers settle
MOVES OFFS(pick, 0, 0, 100) SPEED 120 mm/s

MOVEJ OFFS(place, 0, 0, 100)
MOVES place SPEED 100 mm/s
OPEN
DELAY 500 ms
MOVES OFFS(place, 0, 0, 100) SPEED 120 mm/s
HOME
