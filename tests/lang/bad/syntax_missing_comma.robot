# a comma is missing between two joint angles
MOVEJ 0, 90 -90, -90, 0
MOVEJ 0, 90, -90 -90 0
