# A target beyond the arm's reach, with the nearest reachable point as the fix.
POS far = XYZPR(900, 0, 300, -90, 0)
MOVEJ far
