"""Robot files, one per robot (mtof_gym.robots), shipped inside the package."""
