"""The scripted expert: demonstrations for every task, and the switching oracle (upper bound)."""
