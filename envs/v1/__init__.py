"""The v1 scenario files, frozen at their last definition (CHANGELOG.md, "Environments")."""
