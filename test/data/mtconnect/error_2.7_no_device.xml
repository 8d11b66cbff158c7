<?xml version="1.0" encoding="UTF-8"?>
<MTConnectError xmlns:m="urn:mtconnect.org:MTConnectError:2.7" xmlns="urn:mtconnect.org:MTConnectError:2.7" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="urn:mtconnect.org:MTConnectError:2.7 /schemas/MTConnectError_2.7.xsd">
  <Header creationTime="2025-05-06T10:22:02Z" sender="agent" instanceId="1746526800" version="2.7.0.0" bufferSize="131072"/>
  <Errors>
    <NoDevice errorCode="NO_DEVICE">
      <ErrorMessage>Could not find the device 'LinuxCN'</ErrorMessage>
      <Request>MTConnectDevices</Request>
      <URI>/LinuxCN/probe</URI>
    </NoDevice>
  </Errors>
</MTConnectError>
