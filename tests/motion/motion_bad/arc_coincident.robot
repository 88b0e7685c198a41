# The via point equals the start: a circle needs three distinct points.
MOVEJ XYZPR(300, 0, 200, -90, 0)
MOVEC XYZPR(400, 50, 200, -90, 0) VIA XYZPR(300, 0, 200, -90, 0)
