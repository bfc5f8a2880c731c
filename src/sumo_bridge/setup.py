from setuptools import find_packages, setup

package_name = "sumo_bridge"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ['network/*.xml']},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ['config/sumo_bridge.param.yaml', 'config/scenario.yaml', 'config/traffic_models.yaml',
                                                    'config/traffic_models_idm.yaml', 'config/traffic_models_unseen.yaml',
                                                    'config/sensor_models.yaml']),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description='SUMO (libsumo) simulation of the on-ramp merge, its gymnasium environment, the bridge node and the fault relay.',
    license="Apache-2.0",
    entry_points={"console_scripts": ['sumo_bridge_node = sumo_bridge.node:main', 'fault_relay_node = sumo_bridge.fault_relay:main']},
)
