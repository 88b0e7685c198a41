# an Arabic-Indic three where 3 was meant
DELAY ٣
REPEAT ３
END
