# Joint targets outside the limits: each joint named with the nearest allowed value.
JPOS wild = JOINTS(0, 140, -90, 0, 0)
MOVEJ wild
MOVEJ -160, 90, -90, -90, 0
