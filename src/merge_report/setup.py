from setuptools import find_packages, setup

package_name = "merge_report"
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
    description="A self-contained HTML run report of a recording or of evaluate --json results.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["merge_report = merge_report.cli:main"]},
)
