from glob import glob

from setuptools import find_packages, setup

PACKAGE = "socialdqn_agent"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["presets/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    # Unversioned, as requirements.txt explains. What the robot runs (the agent node) is the base;
    # training is an extra (the referee study is the socialdqn_referee package).
    install_requires=["setuptools", "numpy", "torch", "pyyaml", "tqdm", "lz4", "hri_perception", "socialdqn_common",
                      "socialdqn_data"],
    extras_require={"training": ["sim_human", "matplotlib", "ray", "rliable", "arch", "pandas"]},
    zip_safe=False,
    description="SocialDQN: Q-network, replay, DQN learner, training/evaluation CLI and the agent node.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "socialdqn = socialdqn_agent.cli:main",
        "socialdqn_agent = socialdqn_agent.agent_node:main",
    ]},
)
