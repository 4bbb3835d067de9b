from glob import glob

from setuptools import find_packages, setup

PACKAGE = "socialdqn_msgs"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["msg/*.msg"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/msg", glob("socialdqn_msgs/msg/*.msg")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    description="The SocialDQN topic contract: topic names, JSON wire records and bag message definitions.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
)
