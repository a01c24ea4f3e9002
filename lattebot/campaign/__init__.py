"""Campaigns: many brews of one base scenario with what a campaign file varies, and their statistics.

``spec`` (the campaign file and the episodes it draws), ``episode`` (one brew in its own process, one
record), ``runner`` (local pool or Ray, resumable), ``stats`` (Wilson interval, summary), ``figures``,
``command`` (``lattebot campaign``). Sits on top of ``lattebot.brew_command``.
"""
