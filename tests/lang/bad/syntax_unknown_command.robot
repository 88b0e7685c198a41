# ACL and RAPID habits
MOVEL 350, 0, 100, 0, 90, 0
WAIT 2
MOVJ 0, 90, -90, -90, 0
