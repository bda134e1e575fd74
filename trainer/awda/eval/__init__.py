"""Closed-loop evaluation on held-out tasks of any family through the `awda-run` binary.

The family's simulated scene is the robot; `bridge` moves its state and images to the
runtime and the runtime's commands back. Execution logic lives in the runtime only.
"""
