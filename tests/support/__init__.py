"""What the tests share: independent oracles, test doubles, the canonical problem, a campaign stand-in."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
"""The repository's top folder."""
