from glob import glob

from setuptools import find_packages, setup

PACKAGE = "sim_human"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*.json", "data/*.csv", "data/tables/*/*.csv"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools", "numpy", "opencv-python-headless", "gymnasium", "scikit-image", "socialdqn_common"],
    zip_safe=False,
    description="SimDRLSR's simulated human for SocialDQN",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={"console_scripts": ["sim_human = sim_human.node:main"]},
)
