"""The waypoint model: soft-DTW, trunks, attention, readout and presets."""
