# Both ends are reachable, but the straight line between them passes where the elbow would have
# to bend past its limit.
MOVEJ XYZPR(150, -300, 150, -90, 0)
MOVES XYZPR(150, 300, 150, -90, 0) SPEED 50 mm/s
