"""The planning policies (references, warm and cold starts, mode search, plan checks) and the loop."""
