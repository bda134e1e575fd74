"""Closed-loop evaluation on held-out Meta-World tasks through the `awda-run` binary.

The Meta-World env is the robot; `bridge` moves its state and images to the runtime and
the runtime's commands back. Execution logic lives in the runtime only.
"""
