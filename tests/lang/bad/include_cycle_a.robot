INCLUDE "include_cycle_b.robot"
HOME
