# Nearly colinear points: a valid circle, but far larger than the arm can follow.
MOVEJ XYZPR(300, 0, 200, -90, 0)
MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, 0.5, 200, -90, 0)
