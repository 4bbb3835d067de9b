from glob import glob

from setuptools import find_packages, setup

PACKAGE = "socialdqn_data"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    # Unversioned, as requirements.txt explains, except a floor where this package needs an API that older
    # releases lack: bag.py flushes through mcap's public Writer.flush (the recorder's bounded loss on SIGKILL).
    install_requires=["setuptools", "numpy", "pyyaml", "tqdm", "rosbags", "mcap>=1.6", "hri_perception",
                      "socialdqn_common"],
    zip_safe=False,
    description="SocialDQN's recorded data: the recorder node, the bag writer and reader, the offline dataset.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "socialdqn_recorder = socialdqn_data.recorder_node:main",
    ]},
)
