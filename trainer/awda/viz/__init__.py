"""Pictures a person can open: contact sheets of trajectories and labels."""
