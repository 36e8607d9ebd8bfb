"""Controllers that follow a generated trajectory: the PID via-point controller (4.2.3.3)."""
