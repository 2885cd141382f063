"""The eight tasks of the two workstations: specs, phase tracking, success and failures."""
