"""The package's tests import their shared helpers (``bag_messages``) from this folder."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
