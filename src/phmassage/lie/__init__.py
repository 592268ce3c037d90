"""phmassage.lie (see docs/developer.md)."""
