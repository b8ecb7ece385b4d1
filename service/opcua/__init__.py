"""OPC UA for ISA-95 Job Control (OPC 10031-4): a plant MES hands inspections to thermoplan.

model      the companion specification's NodeSet in the address space, its state numbers
receiver   job orders on the thermoplan store (the state machine mapped onto jobs)
responses  job orders and responses as the specification's structures
security   API-key user names, Basic256Sha256, trusted client certificates
structures the specification's structures (made by asyncua at run time) as typed Protocols
server     the server: methods, the store watcher and the status events
"""

from service.opcua.server import APP_URI, JobControlServer

__all__ = ["APP_URI", "JobControlServer"]
