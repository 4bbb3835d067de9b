from setuptools import find_packages, setup

PACKAGE = "socialdqn_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["interfaces/*/*.msg"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "opencv-python-headless"],
    zip_safe=False,
    description="The vocabulary the SocialDQN nodes share: topic names, wire records, QoS, the node runtime.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
)
