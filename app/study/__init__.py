"""The study engine: protocol models, counterbalancing, questionnaires, the step machine.

Imports ``app.afs`` only; nothing here knows about the web or the database.
"""
