from setuptools import find_packages, setup

PACKAGE = "socialdqn_referee"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["web/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "opencv-python-headless", "flask", "socialdqn_common", "socialdqn_data",
                      "socialdqn_agent"],
    zip_safe=False,
    description="The SocialDQN referee study: scenarios exported from bags, the referees' web page, Table 2.",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    # `socialdqn referee ...`: the socialdqn command finds its subcommands under this group
    entry_points={"socialdqn.commands": ["referee = socialdqn_referee.cli:add_parser"]},
)
