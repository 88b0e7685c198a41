INCLUDE "does_not_exist.robot"
HOME
