import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
# Same numeric settings as the stage commands in dvc.yaml.
os.environ.setdefault("LP_NUM_THREADS", "1")
os.environ.setdefault("LP_NATIVE_VECTOR_WIDTH", "256")
