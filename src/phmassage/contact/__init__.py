"""phmassage.contact (see docs/developer.md)."""
