"""Research tools outside the product: probes, localization, hand-follow, rollout recording."""
