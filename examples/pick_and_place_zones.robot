# pick_and_place.robot with fly-by zones where nothing needs the arm to stop: the approach
# points above the stations. The pick and place points stay FINE (the default): the gripper
# closes and opens there, so the arm must be at rest in position.

POS pick  = XYZPR(350, -100, 120, -90, 0)
POS place = XYZPR(350, 100, 120, -90, 0)

SPEED 50
HOME
OPEN

MOVEJ OFFS(pick, 0, 0, 100) ZONE 30 mm   # fly by the approach point into the straight descent
MOVES pick SPEED 20%
CLOSE
DELAY 0.5 s
MOVES OFFS(pick, 0, 0, 100) SPEED 120 mm/s ZONE 40 mm

MOVEJ OFFS(place, 0, 0, 100) ZONE 30 mm
MOVES place SPEED 100 mm/s
OPEN
DELAY 500 ms
MOVES OFFS(place, 0, 0, 100) SPEED 120 mm/s ZONE 40 mm
HOME
