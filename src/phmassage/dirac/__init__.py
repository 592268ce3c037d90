"""phmassage.dirac (see docs/developer.md)."""
