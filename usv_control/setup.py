from setuptools import find_packages, setup

package_name = "usv_control"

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
        "Path following (Rezende vector field + feedforward/PID velocity tracking) and thrust"
        " allocation for four tilted thrusters."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "path_follower = usv_control.follower_node:main",
            "thrust_allocator = usv_control.allocator_node:main",
            "manoeuvre = usv_control.manoeuvre_node:main",
        ],
    },
)
