PROC ping()
  OPEN
  CALL pong()
END
PROC pong()
  CLOSE
  CALL ping()
END
CALL ping()
