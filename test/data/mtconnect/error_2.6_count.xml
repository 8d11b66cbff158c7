<?xml version="1.0" encoding="UTF-8"?>
<MTConnectError xmlns:m="urn:mtconnect.org:MTConnectError:2.6" xmlns="urn:mtconnect.org:MTConnectError:2.6" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="urn:mtconnect.org:MTConnectError:2.6 /schemas/MTConnectError_2.6.xsd">
  <Header creationTime="2025-05-06T10:21:31Z" sender="agent" instanceId="1746526800" version="2.6.0.0" bufferSize="512"/>
  <Errors>
    <OutOfRange errorCode="OUT_OF_RANGE">
      <ErrorMessage>'count' must be less than 513</ErrorMessage>
      <Request>MTConnectStreams</Request>
      <URI>/sample?from=100&amp;count=1000</URI>
      <QueryParameter name="count">
        <Value>1000</Value>
        <Minimum>-512</Minimum>
        <Maximum>512</Maximum>
      </QueryParameter>
    </OutOfRange>
  </Errors>
</MTConnectError>
