# The via point on the line from start to target: no circle is defined.
MOVEJ XYZPR(300, 0, 200, -90, 0)
MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, 0, 200, -90, 0)
