POS pick = XYZPR(350, 0, 50, -90, 0)
REPEAT 2
	MOVES  pikc	# tab-indented
END
