"""Webhooks (DESIGN §19): endpoints, deliveries, their signatures and the sender."""
