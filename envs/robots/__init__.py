"""Robot files, one per robot (mtof_gym.robots.spec), shipped inside the package."""
