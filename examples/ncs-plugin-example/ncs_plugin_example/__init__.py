"""Example ncs-des plugins (see ncs-des's docs/plugins.md)."""
