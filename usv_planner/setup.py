from setuptools import find_packages, setup

package_name = "usv_planner"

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
        "Coverage planner: mission loading, minimal convex decomposition (Keil), MSA merging "
        "(Huang), asymmetric TSP tour, boustrophedon lanes."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "coverage_planner = usv_planner.planner_node:main",
        ],
    },
)
