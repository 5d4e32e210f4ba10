"""Shared pytest set-up: tests import the independent release oracle from this folder."""
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
torch.set_num_threads(2)
