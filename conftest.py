"""pytest: make the packages' Python libraries importable without sourcing a catkin workspace."""
import pathlib
import sys

for _lib in sorted(pathlib.Path(__file__).parent.glob("src/*/src")):
    if str(_lib) not in sys.path:
        sys.path.insert(0, str(_lib))
