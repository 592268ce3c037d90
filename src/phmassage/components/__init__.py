"""phmassage.components (see docs/developer.md)."""
