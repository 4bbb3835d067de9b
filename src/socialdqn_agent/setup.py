from glob import glob

from setuptools import find_packages, setup

PACKAGE = "socialdqn_agent"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["presets/*.yaml", "referee/web/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    # Unversioned, as requirements.txt explains, except a floor where this package needs an API that older
    # releases lack: bag.py flushes through mcap's public Writer.flush (the recorder's bounded loss on SIGKILL).
    # what the robot runs (agent and recorder nodes); training and the referee study are extras
    install_requires=["setuptools", "numpy", "torch", "pyyaml", "tqdm", "lz4", "rosbags", "mcap>=1.6",
                      "hri_perception", "socialdqn_common"],
    extras_require={"training": ["sim_human", "matplotlib", "ray", "rliable", "pandas"], "referee": ["flask"]},
    zip_safe=False,
    description="SocialDQN: Q-network, replay, DQN learner, training/evaluation CLI and the agent and recorder nodes.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "socialdqn = socialdqn_agent.cli:main",
        "socialdqn_agent = socialdqn_agent.agent_node:main",
        "socialdqn_recorder = socialdqn_agent.recorder_node:main",
    ]},
)
