"""The study on a real Franka: a robot backend for the live loop (franky), and its safety rules.

``app.robot.safety`` is pure and always importable; ``app.robot.franka`` needs franky
(``pip install -e '.[robot]'``) and says so clearly when it is missing.
"""
