"""v2gctl: V2G voltage regulation research on OpenDSS feeders."""

__version__ = "0.1.0"
