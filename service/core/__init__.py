"""Leaves of the service: settings, logs, metrics, errors, SSRF checks, the rate limit. They
import nothing else of the service."""
