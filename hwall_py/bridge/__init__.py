"""The Unity bridge (docs/unity_bridge.md): the H-Wall authors' Unity UDP protocol in, haptic
targets out.

protocol: the datagram and status codec, and their orientation convention (pure functions).
translator: datagrams -> targets (validation, the controller's rules, target ids, silence).
controller_rules: the controller's validateTarget with its configuration and map.
server: the UDP socket around a Translator.
client: a reference client that sends what the authors' Unity scripts send.
The ROS node is scripts/hwall_unity_bridge.
"""
