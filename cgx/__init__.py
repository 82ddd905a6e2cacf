"""cgx: contact-guided exploration with Multi-Critic PPO for non-prehensile locomanipulation."""

__version__ = "0.1.0"
