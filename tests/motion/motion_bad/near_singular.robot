# The elbow almost stretched: small tool motions need large joint motions here.
MOVEJ 0, 30, 1, -20, 0
