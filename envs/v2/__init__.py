"""The v2 scenario files that have a newer version, frozen at their last definition (CHANGELOG.md,
"Environments")."""
