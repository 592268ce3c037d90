"""phmassage.tasks (see docs/developer.md)."""
