"""Run-time additions that wrap any policy: estimated poses, the resting filter, the regrasp."""
