from setuptools import find_packages, setup

package_name = "usv_logging"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="USV lake-cleaning team",
    maintainer_email="usv@example.com",
    description=(
        "rosbag2-compatible mcap recording, replay and recovery of lake runs (profile ros2, "
        "ros2msg schemas, cdr messages)."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "mcap_recorder = usv_logging.mcap_recorder_node:main",
            "mcap_replay = usv_logging.mcap_replay_node:main",
            "mcap_recover = usv_logging.mcap_recovery:main",
        ],
    },
)
