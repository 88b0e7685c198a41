PROC spin()
  MOVEJ 0, 90, -90, -90, 0
  CALL spin()
END
CALL spin()
