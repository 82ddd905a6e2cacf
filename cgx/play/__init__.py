"""Rollouts for people: videos, policy export, the goals figure and the demo (over experiments and report)."""
