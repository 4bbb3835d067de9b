from glob import glob

from setuptools import find_packages, setup

PACKAGE = "pepper_bridge"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools", "pyyaml", "socialdqn_common"],
    extras_require={"naoqi": ["qi"]},
    zip_safe=False,
    description="Maps SocialDQN actions to NAOqi or to the simulated human.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "pepper_bridge = pepper_bridge.node:main",
        "naoqi_standin = pepper_bridge.standin:main",
        "pepper_trigger = pepper_bridge.trigger:main",
        "naoqi_camera = pepper_bridge.naoqi_camera:main",
    ]},
)
