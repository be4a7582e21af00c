"""The v0 scenario files, frozen at their last definition (CHANGELOG.md, "Environments")."""
