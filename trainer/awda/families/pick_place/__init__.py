"""The pick-place family: robosuite's bins scene, Sawyer demonstrations, Panda execution."""
