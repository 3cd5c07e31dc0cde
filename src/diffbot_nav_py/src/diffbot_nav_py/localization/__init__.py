"""Localisation without a pose: the global pose search, the turn/search/leg state machine, the lost check."""
