//! rtik's wire contract: the payloads and service names every process
//! shares. Filled in with the controller process (issue 3).
