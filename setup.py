"""Ships the top-level assets/ and tasks/ folders inside the built package.

The repository keeps MJCF assets and task specs at the top level (they are data, not code), but an
installed package must carry them: this build step copies both into ``cirl_mujoco/`` of the build,
where ``cirl_mujoco.paths`` finds them.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).parent
DATA_DIRS = ("assets", "tasks")


class BuildPyWithData(build_py):
    def run(self):
        super().run()
        for name in DATA_DIRS:
            target = Path(self.build_lib) / "cirl_mujoco" / name
            if target.exists():
                shutil.rmtree(target)
            shutil.copytree(ROOT / name, target)


setup(cmdclass={"build_py": BuildPyWithData})
