"""An episode command for the crash tests: episode 00000 aborts (SIGABRT, as a crashing MuJoCo
would), episode 00001 hangs; every other episode runs the real ``lattebot.campaign.episode``."""

import os
import sys
import time
from pathlib import Path

d = Path(sys.argv[1])
if d.name == "00000":
    print("simulated crash", file=sys.stderr, flush=True)
    os.abort()
if d.name == "00001":
    time.sleep(3600)
os.execv(sys.executable, [sys.executable, "-m", "lattebot.campaign.episode", *sys.argv[1:]])
