"""phmassage.simulate (see docs/developer.md)."""
