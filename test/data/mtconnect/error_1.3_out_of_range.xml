<?xml version="1.0" encoding="UTF-8"?>
<MTConnectError xmlns:m="urn:mtconnect.org:MTConnectError:1.3" xmlns="urn:mtconnect.org:MTConnectError:1.3" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="urn:mtconnect.org:MTConnectError:1.3 http://schemas.mtconnect.org/schemas/MTConnectError_1.3.xsd">
  <Header creationTime="2025-05-06T10:23:11Z" sender="agent" instanceId="1746526800" version="1.3.0.18" bufferSize="131072"/>
  <Errors>
    <Error errorCode="OUT_OF_RANGE">'from' must be greater than 10904771</Error>
  </Errors>
</MTConnectError>
