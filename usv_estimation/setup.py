from setuptools import find_packages, setup

package_name = "usv_estimation"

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
    description="EKF fusing the IMU and RTK GPS into odometry in the map frame (filterpy).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ekf = usv_estimation.ekf_node:main",
        ],
    },
)
