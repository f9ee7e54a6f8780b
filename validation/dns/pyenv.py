"""For the validation scripts here that need PyPI packages (numpy,
particula): on a machine without them, a venv of their own at
${DNS_WORK:-/tmp}/pvenv, then the script again under it."""
import os
import subprocess
import sys


def rerun_in_venv(packages):
    venv = os.path.join(os.environ.get("DNS_WORK", "/tmp"), "pvenv")
    py = os.path.join(venv, "bin", "python")
    if os.environ.get("SOOTPATH_VENV_BOOTSTRAPPED"):
        sys.exit(f"{', '.join(packages)} still not importable under {py}")
    if not os.path.exists(py):
        subprocess.run([sys.executable, "-m", "venv", venv], check=True, stdout=sys.stderr)
    subprocess.run([py, "-m", "pip", "install", "--quiet", *packages], check=True, stdout=sys.stderr)
    os.environ["SOOTPATH_VENV_BOOTSTRAPPED"] = "1"
    os.execv(py, [py] + sys.argv)
